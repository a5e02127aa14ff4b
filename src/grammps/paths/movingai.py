"""Moving AI grid benchmarks: ``.map`` files and ``.scen`` scenario files.

Format (Sturtevant 2012, https://movingai.com/benchmarks/formats.html): a ``.map`` file is a
header ``type octile`` / ``height H`` / ``width W`` / ``map`` and ``H`` lines of ``W``
characters. ``.``, ``G`` and ``S`` (swamp) are passable; ``@``, ``O``, ``T`` (trees) are not;
``W`` (water, which only water may enter) is read as an obstacle. A ``.scen`` file is a
``version 1`` line and one problem a line: ``bucket map width height start_x start_y goal_x
goal_y optimal_length``, with the optimum for 8-connected moves of cost 1 and ``sqrt(2)`` and
no corner cutting — exactly the graph of :class:`~grammps.paths.grid.GridMap` on free cells.
A scenario's ``(x, y)`` is the cell ``(y, x)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grammps.errors import InputError
from grammps.paths.grid import Cell, GridMap

__all__ = ["ScenProblem", "read_map", "read_scen"]

_PASSABLE = frozenset(".GS")
_BLOCKED = frozenset("@OTW")


def _read_text(path: str | Path) -> str:
    try:
        return Path(path).read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the file ({exc})") from None


def read_map(path: str | Path, *, resolution: float = 1.0) -> GridMap:
    """Read a Moving AI ``.map`` file; raise :class:`InputError` when it is malformed.

    The map's origin is ``(0, 0)``; line ``y`` of the grid is row ``y``.
    """
    lines = _read_text(path).splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        elif parts:
            raise InputError(f"{path}, line {i + 1}: expected 'key value' or 'map'")
        i += 1
    if i == len(lines):
        raise InputError(f"{path}: no 'map' line: not a Moving AI map")
    try:
        height = int(header["height"])
        width = int(header["width"])
    except (KeyError, ValueError):
        raise InputError(f"{path}: the header needs integer 'height' and 'width'") from None
    if height < 1 or width < 1:
        raise InputError(f"{path}: height and width must be positive")
    body = [ln.rstrip("\r\n") for ln in lines[i + 1 : i + 1 + height]]
    if len(body) < height:
        raise InputError(f"{path}: expected {height} map lines, found {len(body)}")
    costs = np.ones((height, width))
    for y, row in enumerate(body):
        if len(row) != width:
            raise InputError(
                f"{path}, line {i + 2 + y}: expected {width} characters, found {len(row)}"
            )
        for x, ch in enumerate(row):
            if ch in _BLOCKED:
                costs[y, x] = math.inf
            elif ch not in _PASSABLE:
                raise InputError(
                    f"{path}, line {i + 2 + y}, column {x + 1}: unknown terrain {ch!r}"
                )
    return GridMap(costs, (0.0, 0.0), resolution)


@dataclass(frozen=True)
class ScenProblem:
    """One problem of a ``.scen`` file.

    ``start`` and ``goal`` are ``(x, y)`` as in the file; :attr:`start_cell` and
    :attr:`goal_cell` are the grid cells ``(y, x)``. ``expected`` is the stated optimum and
    ``expected_text`` its spelling in the file, whose last digit tells its precision.
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    expected: float
    expected_text: str

    @property
    def start_cell(self) -> Cell:
        """The start as a cell ``(row, col) = (y, x)``."""
        return (self.start[1], self.start[0])

    @property
    def goal_cell(self) -> Cell:
        """The goal as a cell ``(row, col) = (y, x)``."""
        return (self.goal[1], self.goal[0])

    @property
    def tolerance(self) -> float:
        """How far the stated optimum may be from the true one.

        Measured on the files (``docs/paths.md``): optima are *truncated*, not rounded, to
        their last printed digit — at least 6 significant digits (``%g`` drops trailing zeros:
        ``2`` means ``2.00000``) — and the 8-decimal ones were summed with ``sqrt(2)`` taken as
        ``1.414213562``, which is off by 4e-10 a diagonal move. So: one unit of the last
        significant digit, or 1e-9 of the value, whichever is larger.
        """
        v = abs(self.expected)
        mant = self.expected_text.lower().split("e")[0].lstrip("+-")
        digits = len(mant.replace(".", "").lstrip("0")) or 1
        if v == 0:
            return 1e-5
        unit = 10.0 ** (math.floor(math.log10(v)) - max(digits, 6) + 1)
        return max(unit, 1e-9 * v)


def read_scen(path: str | Path) -> list[ScenProblem]:
    """Read a Moving AI ``.scen`` file (version 1); raise :class:`InputError` when malformed."""
    lines = _read_text(path).splitlines()
    out: list[ScenProblem] = []
    for n, line in enumerate(lines, start=1):
        if not line.strip() or (n == 1 and line.split()[0].lower() == "version"):
            continue
        parts = line.split("\t") if "\t" in line else line.split()
        parts = [p.strip() for p in parts if p.strip()]
        if len(parts) != 9:
            raise InputError(f"{path}, line {n}: expected 9 fields, found {len(parts)}")
        try:
            bucket, width, height, sx, sy, gx, gy = (int(parts[i]) for i in (0, 2, 3, 4, 5, 6, 7))
            expected = float(parts[8])
        except ValueError:
            raise InputError(f"{path}, line {n}: expected integers and a number") from None
        out.append(
            ScenProblem(bucket, parts[1], width, height, (sx, sy), (gx, gy), expected, parts[8])
        )
    return out
