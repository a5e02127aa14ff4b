"""``grammps path``: shortest path cost on a grid map, or a whole Moving AI scenario.

One query::

    grammps path --map FILE --from X,Y --to X,Y [--json]

prints the cost and the path (cell centres, world coordinates) from one world point to
another; exit status 1 when there is no path. A scenario::

    grammps path --map FILE.map --scen FILE.scen [--json] [--limit N]

solves every problem of a Moving AI ``.scen`` file (its ``x, y`` are cell columns and rows)
and prints, per problem, the cost found, the stated optimum and the difference, then a summary;
exit status 1 when any difference exceeds the file's precision. With ``--json`` one JSON object
a line, one per problem (``start``, ``goal``, ``cost`` — ``null`` when unreachable —,
``expected`` and more), and no summary.

Maps: ``.map`` (Moving AI), ``.png`` (occupancy image: dark = obstacle) or ``.npy`` (a numpy
array of costs, or booleans with ``True`` = obstacle); ``--resolution`` and ``--origin`` place
PNG and numpy maps in the world.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

from grammps.errors import InputError
from grammps.paths.dstar import DStarLite
from grammps.paths.grid import MAX_COORDINATE, MAX_RESOLUTION, MIN_RESOLUTION, GridMap
from grammps.paths.movingai import read_map, read_scen

__all__ = ["add_arguments", "load_map", "run"]


def _pair(text: str) -> tuple[float, float]:
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return (x, y)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``path`` sub-command's arguments."""
    parser.add_argument("--map", required=True, metavar="FILE", help=".map, .png or .npy map")
    parser.add_argument("--from", dest="start", type=_pair, metavar="X,Y", help="start point")
    parser.add_argument("--to", dest="goal", type=_pair, metavar="X,Y", help="goal point")
    parser.add_argument("--scen", metavar="FILE", help="a Moving AI scenario file to solve")
    parser.add_argument("--limit", type=int, metavar="N", help="only the first N problems")
    parser.add_argument(
        "--resolution", type=float, default=1.0, help="cell size of a PNG/numpy map (default 1)"
    )
    parser.add_argument(
        "--origin",
        type=_pair,
        default=(0.0, 0.0),
        metavar="X,Y",
        help="world position of a PNG/numpy map's corner (default 0,0)",
    )
    parser.add_argument("--json", action="store_true", help="JSON output")


def load_map(
    path: str, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)
) -> GridMap:
    """Read a map by its extension; raise :class:`InputError` when that fails.

    Maps larger than :data:`~grammps.paths.grid.MAX_CELLS` cells are refused before anything
    is allocated; ``resolution`` must lie in ``[MIN_RESOLUTION, MAX_RESOLUTION]``.
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise InputError(f"--resolution must be a positive number, got {resolution}")
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise InputError(
            f"--resolution must be from {MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} "
            f"(world units a cell), got {resolution:g}"
        )
    if not all(abs(v) <= MAX_COORDINATE for v in origin):
        raise InputError(
            f"--origin must lie within +-{MAX_COORDINATE:g}, got {origin[0]:g},{origin[1]:g}"
        )
    suffix = Path(path).suffix.lower()
    if suffix == ".map":
        return read_map(path, resolution=resolution)
    if suffix == ".png":
        return GridMap.from_png(path, resolution=resolution, origin=origin)
    if suffix == ".npy":
        return GridMap.from_npy(path, resolution=resolution, origin=origin)
    raise InputError(f"{path}: unknown map format {suffix or '(none)'!r}: use .map, .png or .npy")


_WIDTHS = (5, 6, 11, 11, 14, 14, 10)


def _fmt(v: float) -> str:
    return "inf" if math.isinf(v) else f"{v:.6f}"


def _cell_of(grid: GridMap, point: tuple[float, float], what: str) -> tuple[int, int]:
    if not grid.contains(point):
        x0, x1, y0, y1 = grid.extent
        raise InputError(
            f"--{what} {point[0]:g},{point[1]:g} is off the map "
            f"(x in [{x0:g}, {x1:g}), y in [{y0:g}, {y1:g}))"
        )
    return grid.world_to_cell(point)


def _one_query(grid: GridMap, args: argparse.Namespace) -> int:
    start = _cell_of(grid, args.start, "from")
    goal = _cell_of(grid, args.goal, "to")
    t0 = time.perf_counter()
    planner = DStarLite(grid, goal)
    cost = planner.cost_to_goal(start)
    path = planner.path_from(start)
    seconds = time.perf_counter() - t0
    points = grid.cells_to_world(path).tolist() if path else []
    if args.json:
        out: dict[str, Any] = {
            "start": list(args.start),
            "goal": list(args.goal),
            "cost": None if math.isinf(cost) else cost,
            "path": points,
            "cells": [list(c) for c in path],
            "expansions": planner.expansions,
            "seconds": seconds,
        }
        print(json.dumps(out))
    elif math.isinf(cost):
        print(
            f"no path from {args.start[0]:g},{args.start[1]:g} to {args.goal[0]:g},{args.goal[1]:g}"
        )
    else:
        print(f"cost {_fmt(cost)}")
        print(f"path {len(path)} cells:", " ".join(f"({x:g},{y:g})" for x, y in points))
    return 0 if math.isfinite(cost) else 1


def _scenario(grid: GridMap, args: argparse.Namespace) -> int:
    problems = read_scen(args.scen)
    if args.limit is not None:
        if args.limit < 0:
            raise InputError(f"--limit must be >= 0, got {args.limit}")
        problems = problems[: args.limit]
    for i, p in enumerate(problems, start=1):
        where = f"{args.scen}, line {p.line}: problem {i}"
        if (p.width, p.height) != (grid.cols, grid.rows):
            raise InputError(
                f"{where} is for a {p.width} x {p.height} map, but {args.map} is "
                f"{grid.cols} x {grid.rows}"
            )
        for what, cell in (("start", p.start_cell), ("goal", p.goal_cell)):
            if not grid.in_bounds(cell):
                raise InputError(
                    f"{where}: {what} {cell[1]},{cell[0]} is off the "
                    f"{grid.cols} x {grid.rows} map {args.map}"
                )
    if not args.json:
        head = ("#", "bucket", "start", "goal", "cost", "expected", "diff")
        print(" ".join(f"{h:>{w}}" for h, w in zip(head, _WIDTHS, strict=True)))
    t0 = time.perf_counter()
    matched = 0
    worst = 0.0
    for i, p in enumerate(problems, start=1):
        cost = DStarLite(grid, p.goal_cell).cost_to_goal(p.start_cell)
        d = cost - p.expected
        ok = abs(d) <= p.tolerance
        matched += ok
        worst = max(worst, abs(d))
        if args.json:
            row = {
                "problem": i,
                "bucket": p.bucket,
                "start": list(p.start),
                "goal": list(p.goal),
                "cost": None if math.isinf(cost) else cost,
                "expected": p.expected,
                "difference": None if math.isinf(d) else d,
                "tolerance": p.tolerance,
                "match": ok,
            }
            print(json.dumps(row))
        else:
            s = f"{p.start[0]},{p.start[1]}"
            g = f"{p.goal[0]},{p.goal[1]}"
            flag = "" if ok else "  MISMATCH"
            cols = (str(i), str(p.bucket), s, g, _fmt(cost), p.expected_text, f"{d:.2e}")
            print(" ".join(f"{c:>{w}}" for c, w in zip(cols, _WIDTHS, strict=True)) + flag)
    seconds = time.perf_counter() - t0
    if not args.json:
        print(
            f"{len(problems)} problems, {matched} optimal to the file's precision, "
            f"{len(problems) - matched} mismatches; largest |difference| {worst:.3g}; "
            f"{seconds:.2f} s"
        )
    return 0 if matched == len(problems) else 1


def run(args: argparse.Namespace) -> int:
    """Run ``grammps path``; return the exit status."""
    if args.scen is not None:
        if args.start is not None or args.goal is not None:
            raise InputError("give either --scen or --from/--to, not both")
    elif args.start is None or args.goal is None:
        raise InputError("give --from X,Y and --to X,Y (or --scen FILE)")
    grid = load_map(args.map, args.resolution, args.origin)
    if args.scen is not None:
        return _scenario(grid, args)
    return _one_query(grid, args)
