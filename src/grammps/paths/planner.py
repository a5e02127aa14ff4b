"""The path planner protocol: what the cost provider and the vote vectors ask of a planner.

A path planner answers *cost to one goal* and *a cheapest path to it* for any cell of a grid
that changes. :class:`grammps.paths.dstar.DStarLite` (repairs only what a change affects) and
:class:`grammps.paths.dijkstra.DijkstraReplanner` (recomputes from scratch, a baseline) are the
shipped ones; a user's own plugs into :class:`grammps.paths.provider.GridCostProvider` through a
:data:`PathPlannerFactory`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from grammps.paths.grid import Cell, Changes, GridMap

__all__ = ["PathPlanner", "PathPlannerFactory"]

FArr = npt.NDArray[np.float64]


@runtime_checkable
class PathPlanner(Protocol):
    """A path planner to one goal over a changing grid.

    Semantics every implementation keeps (``tests/contracts/test_path_planner_contract.py``
    checks them against scipy's Dijkstra on the same grid):

    * Costs are exact: :meth:`cost_to_goal` is the cost of a cheapest path under the grid's
      moves (:func:`grammps.paths.grid.grid_edges`: 8-connected, no corner cutting, a move
      costs its length times the mean of its two cells' costs), ``inf`` when none exists. The
      goal's own cost is 0, even on an obstacle (from where nothing else reaches it).
    * :meth:`path_from` is ``[cell, ..., goal]`` and costs exactly :meth:`cost_to_goal` of
      ``cell`` (``[]`` when that is ``inf``); ``max_cells`` keeps only its first cells.
    * After :meth:`update` or :meth:`move_goal` every answer is that of the new map or goal
      (when the work happens, at once or at the next query, is the planner's business).
    * :meth:`set_focus` is a hint of where queries will come from: it may change how much work
      a query takes, never its answer.
    * Cells off the grid raise :class:`ValueError`, in queries and in change lists alike.
    """

    @property
    def goal(self) -> Cell:
        """The goal cell."""
        ...

    def cost_to_goal(self, cell: Cell) -> float:
        """Exact cost of the cheapest path from ``cell`` to the goal (``inf``: none)."""
        ...

    def costs_to_goal(self, cells: npt.ArrayLike) -> FArr:
        """:meth:`cost_to_goal` of an ``(k, 2)`` array of cells, in one go."""
        ...

    def path_from(self, cell: Cell, max_cells: int | None = None) -> list[Cell]:
        """A cheapest path ``[cell, ..., goal]`` (its first ``max_cells``), or ``[]``."""
        ...

    def update(self, changes: Changes) -> None:
        """Take new cell costs into account."""
        ...

    def move_goal(self, goal: Cell) -> None:
        """Plan to another goal cell from now on."""
        ...

    def set_focus(self, cells: npt.ArrayLike, radius: float | npt.ArrayLike = 0.0) -> None:
        """Where the queries will come from (a hint; answers never depend on it)."""
        ...


#: makes the planner of one goal: ``factory(grid, goal_cell)`` (e.g. the class
#: :class:`~grammps.paths.dstar.DStarLite` itself)
PathPlannerFactory = Callable[[GridMap, Cell], PathPlanner]
