"""Travel costs for the mission planner, from one path planner per goal.

:class:`CostProvider` is the protocol the base station of a simulation asks for costs (the
mission planner's :class:`grammps.mission.metric.TravelCosts`, plus the path planners behind
them, kept up to date as the map changes and the robots move); :class:`GridCostProvider` is the
shipped implementation, over a grid with one :class:`~grammps.paths.planner.PathPlanner` per
goal made by a :data:`~grammps.paths.planner.PathPlannerFactory` (default: D* Lite).

:class:`GridCostProvider` implements :class:`grammps.mission.metric.TravelCosts` over a grid:
``robot_to_goal(r, g)`` is the planner of ``g`` queried at ``r``'s cell, ``goal_to_goal(a, b)``
the planner of ``b`` queried at ``a``'s cell. Costs are path costs in world units (a free
cell-to-cell move costs its length); a leg takes ``cost / speed``. Robots and goals stand for
their cells' centres.

All costs one planner owes are settled in one search and kept until something changes
(:attr:`GridCostProvider.version` tells when): the mission planner may ask for them in any
order and as often as it likes.

The planners are focused (they search only as far as the costs asked for need) but, by
default, without a heuristic: a goal's planner owes costs to every robot and every other goal,
all around it, so its search is a Dijkstra ball bounded by the farthest of them (the first one
by the fast one-key kernel), and repairs stop at that bound. Pointing the heuristic at the
robots (``focus_robots=True``) can pay off with few robots and goals close together. On the
mission benchmark (``benchmarks/bench_paths_provider.py``: 6 goals, 3 robots sensing and moving
on a 512 x 512 map for 300 steps, a cost table every 10 steps, a vote vector per robot and
step; median of 3) the default took 1.40 s, robots as anchors 1.69 s, full-field planners
1.69 s — all exact.

A robot on an obstacle cell (the map grew around it, or it was pushed into caution it could
not see) still gets a cost: it escapes in a straight line to the nearest traversable cell
(centre to centre, charged as free terrain) and goes on from there — of the traversable cells
within one diagonal step of the nearest distance, the cheapest in total. With no traversable
cell on the map its costs are ``inf``. Goals get no such treatment: a goal on an obstacle is
unreachable (``inf``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import partial
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from grammps.errors import InputError
from grammps.mission.metric import TravelCosts
from grammps.paths.dstar import DStarLite
from grammps.paths.grid import Cell, Changes, GridMap, Point
from grammps.paths.planner import PathPlanner, PathPlannerFactory

__all__ = ["CostProvider", "CostProviderFactory", "GridCostProvider"]

IArr = npt.NDArray[np.int64]
FArr = npt.NDArray[np.float64]


@runtime_checkable
class CostProvider(TravelCosts, Protocol):
    """Travel costs between robots and goals on a changing map, and the planners behind them.

    A :class:`~grammps.mission.metric.TravelCosts` (what the mission planner asks), plus what
    the base station needs to keep those costs true as the map and the robots move.

    Semantics every implementation keeps (``tests/contracts/test_cost_provider_contract.py``):

    * ``robot_to_goal(r, g)`` is the cost of a cheapest path from the robot's position to the
      goal, ``goal_to_goal(a, b)`` from goal ``a`` to goal ``b`` (0 when ``a == b``), on the
      map as changed so far; ``inf`` when nothing connects them. A leg takes
      ``cost / speed(robot)``.
    * :meth:`robot_path` is a path of cells from the robot's cell to the goal's costing
      :meth:`robot_to_goal` (``[]`` when that is ``inf``); :meth:`planner` is the goal's
      :class:`~grammps.paths.planner.PathPlanner` (read it; change the map through
      :meth:`apply`).
    * :attr:`version` increases whenever any cost may have changed (:meth:`apply` of a
      non-empty change list, a robot or goal moved to another cell), and only then may an
      answer change; :meth:`settle` computes every cost now so that the queries until the
      next change are look-ups.
    * Unknown robot or goal names, positions off the map and speeds that are not positive
      raise :class:`~grammps.errors.InputError`.
    """

    @property
    def version(self) -> int:
        """Increases whenever any cost may have changed."""
        ...

    @property
    def grid(self) -> GridMap:
        """The map as it stands, changes applied."""
        ...

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """Cost from the robot's position to the goal (``inf`` when unreachable)."""
        ...

    def goal_to_goal(self, a: str, b: str) -> float:
        """Cost from goal ``a`` to goal ``b`` (0 when ``a == b``)."""
        ...

    def speed(self, robot: str) -> float:
        """The robot's speed (cost units per time unit), > 0."""
        ...

    def planner(self, goal: str) -> PathPlanner:
        """The path planner of a goal (for votes and paths)."""
        ...

    def robot_path(self, robot: str, goal: str) -> list[Cell]:
        """A cheapest path of cells from the robot's cell to the goal's (``[]``: none)."""
        ...

    def settle(self) -> None:
        """Compute every cost now."""
        ...

    def apply(self, changes: Changes) -> None:
        """Apply a cost change list to the map and every planner."""
        ...

    def set_robot_position(self, robot: str, xy: Point) -> None:
        """Move a robot."""
        ...

    def set_goal_position(self, goal: str, xy: Point) -> None:
        """Move a goal."""
        ...

    def set_speed(self, robot: str, speed: float) -> None:
        """Change a robot's speed."""
        ...


#: makes a cost provider: ``factory(grid, goals, robots, speeds)`` with goal and robot names
#: mapped to world positions and robot names to speeds (e.g. :class:`GridCostProvider`)
CostProviderFactory = Callable[
    [GridMap, Mapping[str, Point], Mapping[str, Point], Mapping[str, float]], CostProvider
]


class GridCostProvider:
    """Robot-to-goal and goal-to-goal costs on a grid, one path planner per goal: a
    :class:`CostProvider`.

    Parameters
    ----------
    grid
        The planning map.
    goals
        Goal name -> world position ``(x, y)``.
    robots
        Robot name -> world position ``(x, y)``.
    speeds
        Robot name -> speed (``> 0``, cost units per time unit); missing robots get 1.0.
    planner_factory
        Makes each goal's path planner, ``planner_factory(grid, goal_cell)`` (default:
        :class:`~grammps.paths.dstar.DStarLite`, focused).
    full_field
        Passed to every D* Lite of the default factory (see :mod:`grammps.paths.dstar`); with
        a ``planner_factory`` it must stay ``False``.
    focus_robots
        Point every planner's heuristic at the robots (see above; off by default).
    focus_radius
        With ``focus_robots``: the cells within this distance (world units) of every robot are
        cheap to settle too — the vote arcs' length when the planners also give votes.

    Positions off the map, unknown names and speeds that are not positive raise
    :class:`~grammps.errors.InputError`.
    """

    def __init__(
        self,
        grid: GridMap,
        goals: Mapping[str, Point],
        robots: Mapping[str, Point],
        speeds: Mapping[str, float] | None = None,
        *,
        planner_factory: PathPlannerFactory | None = None,
        full_field: bool = False,
        focus_robots: bool = False,
        focus_radius: float = 0.0,
    ) -> None:
        if not (math.isfinite(focus_radius) and focus_radius >= 0):
            raise ValueError("focus_radius must be finite and >= 0")
        if planner_factory is not None and full_field:
            raise ValueError("full_field applies to the default planners: not with a factory")
        factory: PathPlannerFactory = (
            planner_factory
            if planner_factory is not None
            else partial(DStarLite, full_field=full_field)
        )
        self._grid = grid
        self._costs = grid.costs.copy()
        self._focus_robots = bool(focus_robots)
        self._focus_radius = float(focus_radius)
        self._goal_cells: dict[str, Cell] = {}
        self._goal_pos: dict[str, Point] = {}
        for name, xy in goals.items():
            self._goal_cells[name] = self._cell_of("goal", name, xy)
            self._goal_pos[name] = (float(xy[0]), float(xy[1]))
        self._robot_cells: dict[str, Cell] = {}
        self._robot_pos: dict[str, Point] = {}
        for name, xy in robots.items():
            self._robot_cells[name] = self._cell_of("robot", name, xy)
            self._robot_pos[name] = (float(xy[0]), float(xy[1]))
        self._speeds: dict[str, float] = {}
        for name in self._robot_cells:
            self._speeds[name] = 1.0
        for name, v in (speeds or {}).items():
            if name not in self._robot_cells:
                raise InputError(f"speed given for unknown robot {name!r}")
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"robot {name!r}: speed must be a positive number, got {v}")
            self._speeds[name] = float(v)
        self._planners: dict[str, PathPlanner] = {
            name: factory(grid, cell) for name, cell in self._goal_cells.items()
        }
        self._version = 0
        self._cache: dict[str, dict[Cell, float]] = {}
        self._escape: dict[Cell, list[tuple[Cell, float]]] = {}
        self._refocus(initial=True)

    # ------------------------------------------------------------------ names and cells

    def _cell_of(self, kind: str, name: str, xy: Point) -> Cell:
        try:
            x, y = float(xy[0]), float(xy[1])
        except (TypeError, ValueError, IndexError):
            raise InputError(f"{kind} {name!r}: position must be two numbers, got {xy!r}") from None
        if not (math.isfinite(x) and math.isfinite(y) and self._grid.contains((x, y))):
            x0, x1, y0, y1 = self._grid.extent
            raise InputError(
                f"{kind} {name!r} at ({x:g}, {y:g}) is off the map "
                f"(x in [{x0:g}, {x1:g}), y in [{y0:g}, {y1:g}))"
            )
        return self._grid.world_to_cell((x, y))

    def _robot(self, name: str) -> Cell:
        try:
            return self._robot_cells[name]
        except KeyError:
            raise InputError(f"unknown robot {name!r}") from None

    def _goal(self, name: str) -> Cell:
        try:
            return self._goal_cells[name]
        except KeyError:
            raise InputError(f"unknown goal {name!r}") from None

    @property
    def version(self) -> int:
        """Increases whenever any cost may have changed (map change, robot or goal moved)."""
        return self._version

    @property
    def goals(self) -> dict[str, Point]:
        """Goal name -> position."""
        return dict(self._goal_pos)

    @property
    def robots(self) -> dict[str, Point]:
        """Robot name -> position."""
        return dict(self._robot_pos)

    @property
    def grid(self) -> GridMap:
        """The planning map as it stands, changes applied."""
        return GridMap._trusted(self._costs.copy(), self._grid.origin, self._grid.resolution)

    def planner(self, goal: str) -> PathPlanner:
        """The path planner of a goal (for votes and paths; change the map through
        :meth:`apply`)."""
        self._goal(goal)
        return self._planners[goal]

    def robot_cell(self, robot: str) -> Cell:
        """The cell a robot stands on."""
        return self._robot(robot)

    def goal_cell(self, goal: str) -> Cell:
        """The cell of a goal."""
        return self._goal(goal)

    def settle(self) -> None:
        """Compute every cost now (one search per goal), so that the queries until the next
        :attr:`version` are look-ups: e.g. before a plan that runs against a clock."""
        for goal in self._goal_cells:
            self._table(goal)

    def robot_path(self, robot: str, goal: str) -> list[Cell]:
        """A cheapest path of cells from the robot's cell to the goal's (``[]``: none).

        Its cost is :meth:`robot_to_goal`: a robot on an obstacle cell first steps (in a
        straight line) to the traversable cell it escapes to, so the path starts
        ``[robot cell, escape cell, ...]``.
        """
        cell = self._robot(robot)
        table = self._table(goal)
        best: tuple[float, Cell] | None = None
        for c, d in self._escape_of(cell):
            v = d + table[c]
            if math.isfinite(v) and (best is None or v < best[0]):
                best = (v, c)
        if best is None:
            return []
        path = self._planners[goal].path_from(best[1])
        if not path or best[1] == cell:
            return path
        return [cell, *path]

    # ------------------------------------------------------------------ TravelCosts

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """Cost from the robot's cell to the goal (``inf`` when unreachable)."""
        cell = self._robot(robot)
        table = self._table(goal)
        return min((d + table[c] for c, d in self._escape_of(cell)), default=math.inf)

    def goal_to_goal(self, a: str, b: str) -> float:
        """Cost from goal ``a`` to goal ``b`` (0 when ``a == b``)."""
        cell = self._goal(a)
        if a == b:
            return 0.0
        return self._table(b)[cell]

    def speed(self, robot: str) -> float:
        """The robot's speed."""
        self._robot(robot)
        return self._speeds[robot]

    # ------------------------------------------------------------------ changes

    def set_robot_position(self, robot: str, xy: Point) -> None:
        """Move a robot; :attr:`version` increases when it changes cell."""
        old = self._robot(robot)
        cell = self._cell_of("robot", robot, xy)
        self._robot_pos[robot] = (float(xy[0]), float(xy[1]))
        if cell != old:
            self._robot_cells[robot] = cell
            self._changed()
            self._refocus()

    def set_speed(self, robot: str, speed: float) -> None:
        """Change a robot's speed (costs stay, so :attr:`version` does not change)."""
        self._robot(robot)
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"robot {robot!r}: speed must be a positive number, got {speed}")
        self._speeds[robot] = float(speed)

    def set_goal_position(self, goal: str, xy: Point) -> None:
        """Move a goal (its planner repairs itself); :attr:`version` increases."""
        old = self._goal(goal)
        cell = self._cell_of("goal", goal, xy)
        self._goal_pos[goal] = (float(xy[0]), float(xy[1]))
        if cell != old:
            self._goal_cells[goal] = cell
            self._planners[goal].move_goal(cell)
            self._changed()
            self._refocus()

    def apply(self, changes: Changes) -> None:
        """Apply a change list to the map and every planner; :attr:`version` increases."""
        if not len(changes):
            return
        self._grid.check_changes(changes)
        self._costs[changes.rows, changes.cols] = changes.costs
        for p in self._planners.values():
            p.update(changes)
        self._changed()

    def _changed(self) -> None:
        self._version += 1
        self._cache.clear()
        self._escape.clear()

    # ------------------------------------------------------------------ internals

    def _refocus(self, initial: bool = False) -> None:
        if not (self._focus_robots or initial):
            return  # the focus stays the empty one set at the start (no heuristic)
        robots = sorted(set(self._robot_cells.values())) if self._focus_robots else []
        for p in self._planners.values():
            p.set_focus(robots, self._focus_radius)

    def _escape_of(self, cell: Cell) -> list[tuple[Cell, float]]:
        """``(cell, extra cost)`` options to leave ``cell``: itself when traversable."""
        if math.isfinite(self._costs[cell]):
            return [(cell, 0.0)]
        hit = self._escape.get(cell)
        if hit is not None:
            return hit
        rows, cols = self._costs.shape
        r, c = cell
        found: list[tuple[Cell, float]] = []
        best = math.inf
        k = 1
        while k <= max(rows, cols):
            if k > best + math.sqrt(2.0):
                break
            r0, r1, c0, c1 = (
                max(0, r - k),
                min(rows, r + k + 1),
                max(0, c - k),
                min(cols, c + k + 1),
            )
            block = self._costs[r0:r1, c0:c1]
            rr, cc = np.nonzero(np.isfinite(block))
            rr = rr + r0
            cc = cc + c0
            ring = np.maximum(np.abs(rr - r), np.abs(cc - c)) == k
            for i, j in zip(rr[ring].tolist(), cc[ring].tolist(), strict=True):
                d = math.hypot(i - r, j - c)
                found.append(((i, j), d))
                best = min(best, d)
            k += 1
        res = self._grid.resolution
        out = [(cl, d * res) for cl, d in found if d <= best + math.sqrt(2.0) + 1e-9]
        self._escape[cell] = out
        return out

    def _table(self, goal: str) -> dict[Cell, float]:
        self._goal(goal)
        hit = self._cache.get(goal)
        if hit is not None:
            return hit
        cells: set[Cell] = {c for g, c in self._goal_cells.items() if g != goal}
        for rc in self._robot_cells.values():
            cells.update(c for c, _ in self._escape_of(rc))
        ordered = sorted(cells)
        table: dict[Cell, float] = {}
        if ordered:
            values = self._planners[goal].costs_to_goal(np.array(ordered, dtype=np.int64))
            table = dict(zip(ordered, values.tolist(), strict=True))
        self._cache[goal] = table
        return table
