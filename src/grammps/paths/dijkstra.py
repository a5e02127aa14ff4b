"""A from-scratch replanner: the whole cost field by Dijkstra's algorithm after every change.

:class:`DijkstraReplanner` implements :class:`~grammps.paths.planner.PathPlanner` the simplest
way that is exact: it keeps the grid's costs, and the first query after a change (or a moved
goal) recomputes the goal's whole cost field from nothing; queries until the next change are
look-ups. It is a baseline for D* Lite's incremental repairs (the same answers, a whole search
per change), and a second, independent implementation of the protocol for the contract tests.
Pick it in a scenario with ``parts: {path_planner: dijkstra}``.

Examples
--------
>>> grid = GridMap.from_array(np.ones((4, 4)))
>>> p = DijkstraReplanner(grid, (0, 0))
>>> round(p.cost_to_goal((3, 3)), 6)  # three diagonal moves
4.242641
>>> p.update(Changes.of({(1, 1): math.inf, (2, 2): math.inf}))
>>> round(p.cost_to_goal((3, 3)), 6)  # round the blocked diagonal: 4 + sqrt(2)
5.414214
>>> p.fields  # fields computed so far
2
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from grammps.paths import _dijkstra
from grammps.paths.grid import Cell, Changes, GridMap

__all__ = ["DijkstraReplanner"]

FArr = npt.NDArray[np.float64]
IArr = npt.NDArray[np.int64]

_SQRT2 = math.sqrt(2.0)
_MOVES = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]


class DijkstraReplanner:
    """The cost field to one goal, recomputed from scratch when the map or the goal changes.

    Parameters
    ----------
    grid
        The map; the planner keeps its own copy of the costs, changed by :meth:`update`.
    goal
        The goal cell ``(row, col)``.
    """

    def __init__(self, grid: GridMap, goal: Cell) -> None:
        rows, cols = grid.shape
        self._rows, self._cols = rows, cols
        self._w = cols + 2
        self._resolution = grid.resolution
        cost = np.full((rows + 2, cols + 2), math.inf)
        cost[1:-1, 1:-1] = grid.costs
        self._cost: FArr = cost.reshape(-1)
        self._goal = self._flat(goal)
        self._field: FArr | None = None
        self._focus: list[tuple[Cell, float]] = []
        self.fields = 0
        """How many whole fields it has computed."""

    def _flat(self, cell: Cell) -> int:
        r, c = int(cell[0]), int(cell[1])
        if not (0 <= r < self._rows and 0 <= c < self._cols):
            raise ValueError(f"cell {(r, c)} is off the {self._rows} x {self._cols} map")
        return (r + 1) * self._w + c + 1

    def _flats(self, cells: npt.ArrayLike) -> IArr:
        a = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        r, c = a[:, 0], a[:, 1]
        bad = (r < 0) | (r >= self._rows) | (c < 0) | (c >= self._cols)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(
                f"cell {tuple(a[i].tolist())} is off the {self._rows} x {self._cols} map"
            )
        out: IArr = (r + 1) * self._w + c + 1
        return out

    def _cell(self, flat: int) -> Cell:
        r, c = divmod(int(flat), self._w)
        return (r - 1, c - 1)

    def _dist(self) -> FArr:
        if self._field is None:
            self._field = _dijkstra.cost_field(self._cost, self._w, self._goal, self._resolution)
            self.fields += 1
        return self._field

    # ------------------------------------------------------------------ PathPlanner

    @property
    def goal(self) -> Cell:
        """The goal cell."""
        return self._cell(self._goal)

    @property
    def focus(self) -> list[tuple[Cell, float]]:
        """The focus given (recorded only: a whole field is computed either way)."""
        return list(self._focus)

    def cost_to_goal(self, cell: Cell) -> float:
        """Exact cost of the cheapest path from ``cell`` to the goal; ``inf`` when none."""
        f = self._flat(cell)
        return float(self._dist()[f])

    def costs_to_goal(self, cells: npt.ArrayLike) -> FArr:
        """:meth:`cost_to_goal` of an ``(k, 2)`` array of cells."""
        flats = self._flats(cells)
        out: FArr = self._dist()[flats]
        return out

    def path_from(self, cell: Cell, max_cells: int | None = None) -> list[Cell]:
        """A cheapest path ``[cell, ..., goal]``, ``[]`` when none (first ``max_cells``).

        From each cell the move whose cost plus the next cell's cost to the goal is least (the
        first such in row-major order of the moves): every such step keeps the path cheapest.
        """
        if max_cells is not None and max_cells < 1:
            raise ValueError(f"max_cells must be >= 1, got {max_cells}")
        u = self._flat(cell)
        dist = self._dist()
        if not math.isfinite(dist[u]):
            return []
        limit = self._rows * self._cols if max_cells is None else int(max_cells)
        cost, w = self._cost, self._w
        out = [u]
        while u != self._goal and len(out) < limit:
            best, nxt = math.inf, -1
            for dr, dc in _MOVES:
                v = u + dr * w + dc
                if not math.isfinite(cost[v]):
                    continue
                if (
                    dr
                    and dc
                    and not (math.isfinite(cost[u + dr * w]) and math.isfinite(cost[u + dc]))
                ):
                    continue
                step = _SQRT2 if dr and dc else 1.0
                total = step * self._resolution * 0.5 * (cost[u] + cost[v]) + dist[v]
                if total < best:
                    best, nxt = total, v
            u = nxt
            out.append(u)
        return [self._cell(f) for f in out]

    def update(self, changes: Changes) -> None:
        """Take a change list into account (the next query recomputes the field)."""
        if not len(changes):
            return
        flats = self._flats(changes.cells)
        self._cost[flats] = np.asarray(changes.costs, dtype=np.float64)
        self._field = None

    def move_goal(self, goal: Cell) -> None:
        """Plan to another goal cell (the next query recomputes the field)."""
        f = self._flat(goal)
        if f != self._goal:
            self._goal = f
            self._field = None

    def set_focus(self, cells: npt.ArrayLike, radius: float | npt.ArrayLike = 0.0) -> None:
        """Record where queries will come from; a whole field is computed anyway."""
        flats = self._flats(cells)
        rad = np.broadcast_to(np.asarray(radius, dtype=np.float64), flats.shape)
        if (rad < 0).any() or not np.isfinite(rad).all():
            raise ValueError("focus radii must be finite and >= 0")
        self._focus = [(self._cell(int(f)), float(r)) for f, r in zip(flats, rad, strict=True)]
