"""Benchmark: the cost provider and the vote vectors in a mission-like loop, focused vs full field.

Moving AI's ``random512-20-0`` is the truth; the robots start knowing nothing (all free).
``--goals`` goals and ``--robots`` robots are placed at random; robot ``i`` drives to goal ``i``
(one cell a step, along its goal planner's path), senses a disc of ``--radius`` cells, and the
change lists go to the provider (every planner). Each step every robot asks for a vote vector
(11 arcs, 6 cells long); every ``--cycle`` steps the mission planner asks the whole cost table
(every robot to every goal, every goal to every goal). The same run is done with focused
planners (no heuristic, the provider's default), focused planners pointed at the robots,
and full-field planners; tables are checked against scipy every ``--check`` cycles.

Run: ``python benchmarks/bench_paths_provider.py [--steps 300] [--repeat 3]`` (the median run
of each variant is shown).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from grammps.paths import (
    Changes,
    GridCostProvider,
    GridMap,
    curvature_fan,
    grid_edges,
    read_map,
    votes,
    warmup,
)

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "movingai"


def scipy_table(grid: GridMap, prov: GridCostProvider) -> dict[tuple[str, str], float]:
    src, dst, w = grid_edges(grid)
    n = grid.costs.size
    graph = sp.csr_matrix((w, (src, dst)), shape=(n, n))
    out = {}
    for g in prov.goals:
        gc = prov.goal_cell(g)
        d = np.asarray(dijkstra(graph, indices=gc[0] * grid.cols + gc[1])).reshape(grid.shape)
        for r in prov.robots:
            out[(r, g)] = float(d[prov.robot_cell(r)])
        for a in prov.goals:
            out[(a, g)] = 0.0 if a == g else float(d[prov.goal_cell(a)])
    return out


def run(full: bool, focus_robots: bool, args: argparse.Namespace) -> dict[str, float]:
    truth = read_map(DATA / "random512-20-0.map")
    rng = np.random.default_rng(args.seed)
    free = np.argwhere(np.isfinite(truth.costs))
    pick = free[rng.choice(len(free), args.goals + args.robots, replace=False)]
    pts = [truth.cell_to_world((int(r), int(c))) for r, c in pick]
    goals = {f"G{i}": pts[i] for i in range(args.goals)}
    robots = {f"R{i}": pts[args.goals + i] for i in range(args.robots)}
    known = GridMap(np.ones(truth.shape))
    costs = known.costs.copy()
    t0 = time.perf_counter()
    prov = GridCostProvider(
        known, goals, robots, full_field=full, focus_robots=focus_robots, focus_radius=6.0
    )
    t_build = time.perf_counter() - t0
    k = math.ceil(args.radius)
    offs = np.array(
        [(i, j) for i in range(-k, k + 1) for j in range(-k, k + 1) if i * i + j * j <= k * k]
    )
    fan = curvature_fan(0.5, 11)
    t_apply = t_table = t_votes = 0.0
    n_tables = n_votes = mismatches = 0
    heading = {r: 0.0 for r in robots}
    for step in range(args.steps):
        # sense
        chs = []
        for r in robots:
            cells = offs + np.array(prov.robot_cell(r))
            ok = (cells >= 0).all(axis=1) & (cells[:, 0] < truth.rows) & (cells[:, 1] < truth.cols)
            cells = cells[ok]
            tv = truth.costs[cells[:, 0], cells[:, 1]]
            d = tv != costs[cells[:, 0], cells[:, 1]]
            if d.any():
                chs.append(Changes(cells[d], tv[d]))
                costs[cells[d, 0], cells[d, 1]] = tv[d]
        t0 = time.perf_counter()
        for ch in chs:
            prov.apply(ch)
        t_apply += time.perf_counter() - t0
        # the mission planner's table
        if step % args.cycle == 0:
            t0 = time.perf_counter()
            table = {(r, g): prov.robot_to_goal(r, g) for r in robots for g in goals}
            table.update({(a, g): prov.goal_to_goal(a, g) for a in goals for g in goals})
            t_table += time.perf_counter() - t0
            n_tables += 1
            if n_tables % args.check == 1:
                want = scipy_table(GridMap(costs), prov)
                for key, v in table.items():
                    w = want[key]
                    same = v == w if math.isinf(w) or math.isinf(v) else abs(v - w) <= 1e-9 * w
                    mismatches += not same
        # votes and moves
        for i, r in enumerate(robots):
            g = f"G{i}"
            p = prov.planner(g)
            x, y = prov.robots[r]
            t0 = time.perf_counter()
            votes(p, (x, y, heading[r]), fan, 6.0, known_view(prov, costs))
            t_votes += time.perf_counter() - t0
            n_votes += 1
            path = p.path_from(prov.robot_cell(r), max_cells=2)
            if len(path) > 1:
                (r0, c0), (r1, c1) = path
                heading[r] = math.atan2(r1 - r0, c1 - c0)
                prov.set_robot_position(r, known.cell_to_world(path[1]))
    exp = sum(prov.planner(g).expansions for g in goals)
    return dict(
        build=t_build, apply=t_apply, table=t_table, tables=n_tables, votes=t_votes,
        n_votes=n_votes, mismatches=mismatches, expansions=exp,
        memory=sum(prov.planner(g).nbytes for g in goals),
    )  # fmt: skip


_VIEW: dict[int, GridMap] = {}


def known_view(prov: GridCostProvider, costs: np.ndarray) -> GridMap:
    """The known map as a GridMap, rebuilt only when the provider's version changes."""
    v = prov.version
    if v not in _VIEW:
        _VIEW.clear()
        _VIEW[v] = GridMap._trusted(costs.copy(), (0.0, 0.0), 1.0)
    return _VIEW[v]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=6)
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--radius", type=float, default=3.0)
    ap.add_argument("--cycle", type=int, default=10, help="steps between cost tables")
    ap.add_argument("--check", type=int, default=5, help="tables between scipy checks")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="runs per variant (median shown)")
    args = ap.parse_args(argv)
    warmup()
    print(
        f"cost provider on random512-20-0: {args.goals} goals, {args.robots} robots, "
        f"{args.steps} steps, table every {args.cycle} steps"
    )
    print(
        f"{'planners':<12} {'build s':>8} {'apply s':>8} {'tables s':>9} {'ms/table':>9} "
        f"{'votes s':>8} {'us/vote':>8} {'total s':>8} {'expansions':>11} {'MB':>6} {'mismatch':>8}"
    )
    bad = 0
    variants = (("focused", False, False), ("on robots", False, True), ("full field", True, False))
    results: dict[str, list[dict[str, float]]] = {v[0]: [] for v in variants}
    for _ in range(args.repeat):  # interleaved, so that load changes hit every variant
        for label, full, focus_robots in variants:
            _VIEW.clear()
            results[label].append(run(full, focus_robots, args))
    for label, _, _ in variants:
        runs = sorted(results[label], key=lambda x: x["apply"] + x["table"] + x["votes"])
        r = runs[len(runs) // 2]
        bad += sum(int(x["mismatches"]) for x in runs)
        print(
            f"{label:<12} {r['build']:8.3f} {r['apply']:8.3f} "
            f"{r['table']:9.3f} {1e3 * r['table'] / r['tables']:9.2f} {r['votes']:8.3f} "
            f"{1e6 * r['votes'] / r['n_votes']:8.0f} {r['apply'] + r['table'] + r['votes']:8.3f} "
            f"{int(r['expansions']):11d} "
            f"{r['memory'] / 1e6:6.1f} {int(r['mismatches']):8d}"
        )
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
