"""The path planners' side of the simulation: one D* Lite per goal on the shared map.

:class:`GoalPlanners` keeps a :class:`grammps.paths.dstar.DStarLite` rooted at every goal, fed
with the cost change lists of a :class:`grammps.intercom.mapping.SharedMap`. It answers the
mission planner's cost questions (:class:`MapCosts`, a
:class:`~grammps.mission.metric.TravelCosts`) and votes on a robot's arcs for the goal it is
sent to (:meth:`GoalPlanners.votes`).

Robots and goals stand on cells that may be impassable in the grown map (a robot brushing past
a rock, a goal near a wall): a cost from a point is the cheapest over the cells within one and a
half cells of it, plus the distance to that cell's centre.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from grammps.paths.dstar import DStarLite
from grammps.paths.grid import Changes, GridMap

__all__ = ["GoalPlanners", "MapCosts"]

FArr = npt.NDArray[np.float64]

_NEIGH = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]


class GoalPlanners:
    """A D* Lite per goal over one shared map.

    Parameters
    ----------
    grid
        The grown shared map at the start (geometry and costs).
    goals
        Goal name -> world position.
    """

    def __init__(self, grid: GridMap, goals: Mapping[str, tuple[float, float]]) -> None:
        self.grid = grid
        self.goals = dict(goals)
        self.origin = grid.origin
        self.resolution = grid.resolution
        self.shape = grid.shape
        self.planners: dict[str, DStarLite] = {}
        for g, pos in self.goals.items():
            cell = self._clip(grid.world_to_cell(pos))
            self.planners[g] = DStarLite(grid, cell, full_field=True)
        self.changes_applied = 0

    def _clip(self, cell: tuple[int, int]) -> tuple[int, int]:
        r = min(max(cell[0], 0), self.shape[0] - 1)
        c = min(max(cell[1], 0), self.shape[1] - 1)
        return (r, c)

    def update(self, changes: Changes) -> None:
        """Give every planner a change list."""
        if len(changes) == 0:
            return
        for p in self.planners.values():
            p.update(changes)
        self.changes_applied += len(changes)

    def settle(self) -> None:
        """Repair every planner now (instead of at the next query)."""
        for p in self.planners.values():
            p.compute()

    def cost_from(self, goal: str, point: tuple[float, float]) -> float:
        """Cost from a world point to ``goal`` (see the module docstring)."""
        p = self.planners[goal]
        res = self.resolution
        ox, oy = self.origin
        r0 = math.floor((point[1] - oy) / res)
        c0 = math.floor((point[0] - ox) / res)
        cells = [
            (r0 + dr, c0 + dc)
            for dr, dc in _NEIGH
            if 0 <= r0 + dr < self.shape[0] and 0 <= c0 + dc < self.shape[1]
        ]
        if not cells:
            return math.inf
        arr = np.array(cells, dtype=np.int64)
        costs = p.costs_to_goal(arr)
        cx = ox + (arr[:, 1] + 0.5) * res
        cy = oy + (arr[:, 0] + 0.5) * res
        total = costs + np.hypot(cx - point[0], cy - point[1])
        return float(total.min())

    def costs_from(self, goal: str, points: FArr) -> FArr:
        """:meth:`cost_from` for an ``(k, 2)`` array of points, in one query."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        res = self.resolution
        ox, oy = self.origin
        r0 = np.floor((pts[:, 1] - oy) / res).astype(np.int64)
        c0 = np.floor((pts[:, 0] - ox) / res).astype(np.int64)
        off = np.array(_NEIGH, dtype=np.int64)
        rr = r0[:, None] + off[None, :, 0]
        cc = c0[:, None] + off[None, :, 1]
        inside = (rr >= 0) & (rr < self.shape[0]) & (cc >= 0) & (cc < self.shape[1])
        rc = np.clip(rr, 0, self.shape[0] - 1)
        ccl = np.clip(cc, 0, self.shape[1] - 1)
        d = self.planners[goal].costs_to_goal(np.stack([rc.ravel(), ccl.ravel()], axis=1))
        d = d.reshape(rr.shape)
        cx = ox + (ccl + 0.5) * res
        cy = oy + (rc + 0.5) * res
        total = np.where(inside, d + np.hypot(cx - pts[:, :1], cy - pts[:, 1:]), np.inf)
        out: FArr = total.min(axis=1)
        return out

    def path(self, goal: str, point: tuple[float, float]) -> list[tuple[float, float]]:
        """A cheapest path from a point to ``goal`` as world points (``[]``: none)."""
        p = self.planners[goal]
        cell = self._clip(self.grid.world_to_cell(point))
        best, best_cell = math.inf, cell
        for dr, dc in _NEIGH:
            q = (cell[0] + dr, cell[1] + dc)
            if 0 <= q[0] < self.shape[0] and 0 <= q[1] < self.shape[1]:
                v = p.cost_to_goal(q) + self.resolution * math.hypot(dr, dc)
                if v < best:
                    best, best_cell = v, q
        if not math.isfinite(best):
            return []
        cells = p.path_from(best_cell)
        pts = [self.grid.cell_to_world(c) for c in cells]
        return [(float(point[0]), float(point[1])), *pts, self.goals[goal]]

    def votes(self, goal: str, pose: tuple[float, float, float], samples: FArr) -> FArr:
        """Votes for the arcs of a robot at ``pose`` heading for ``goal``.

        ``samples`` is ``(arcs, k, 3)``: ``s, dx, dy`` in the robot frame. An arc's vote is the
        best ``D(p) + 0.2 s`` over the sample points ``p`` of its far half (at distance ``s``
        along it), where ``D`` is the cost to the goal, and any sample within a cell of the goal
        counts with ``D`` its distance to it: the arc that gets closest to the goal, soonest
        (``inf``: the far half is cut off from the goal).
        """
        p = self.planners[goal]
        x, y, h = pose
        c, s = math.cos(h), math.sin(h)
        wx = x + c * samples[..., 1] - s * samples[..., 2]
        wy = y + s * samples[..., 1] + c * samples[..., 2]
        res = self.resolution
        ox, oy = self.origin
        rr = np.floor((wy - oy) / res).astype(np.int64)
        cc = np.floor((wx - ox) / res).astype(np.int64)
        inside = (rr >= 0) & (rr < self.shape[0]) & (cc >= 0) & (cc < self.shape[1])
        cells = np.stack(
            [np.clip(rr, 0, self.shape[0] - 1), np.clip(cc, 0, self.shape[1] - 1)], axis=-1
        )
        d = p.costs_to_goal(cells.reshape(-1, 2)).reshape(rr.shape)
        d = np.where(inside, d, np.inf)
        gx, gy = self.goals[goal]
        near = np.hypot(wx - gx, wy - gy)
        s_along = samples[..., 0]
        # the far half of each arc tells the arcs apart (near the robot they all look alike);
        # a sample at the goal counts wherever it is
        far = s_along >= 0.5 * s_along.max(axis=1, keepdims=True)
        d = np.where(far, d, np.inf)
        d = np.minimum(d, np.where(near < res, near, np.inf))
        vote: FArr = (d + 0.2 * s_along).min(axis=1)
        return vote


class MapCosts:
    """Travel costs from the path planners: what the mission planner plans with.

    Parameters
    ----------
    planners
        The goal planners.
    positions
        Robot name -> current world position (read at each query; keep it up to date).
    speeds
        Robot name -> speed.
    """

    def __init__(
        self,
        planners: GoalPlanners,
        positions: Mapping[str, tuple[float, float]],
        speeds: Mapping[str, float],
    ) -> None:
        self.planners = planners
        self.positions = positions
        self.speeds = speeds
        self._rg: dict[tuple[str, str], float] | None = None
        self._gg: dict[tuple[str, str], float] | None = None

    def refresh(self) -> None:
        """Fetch every cost afresh, one query per goal (call when robots moved or the map
        changed; until then the costs are the ones fetched last)."""
        robots = list(self.positions)
        goals = list(self.planners.goals)
        rpts = np.array([self.positions[r] for r in robots], dtype=np.float64).reshape(-1, 2)
        gpts = np.array([self.planners.goals[g] for g in goals], dtype=np.float64).reshape(-1, 2)
        rg: dict[tuple[str, str], float] = {}
        gg: dict[tuple[str, str], float] = {}
        for g in goals:
            for r, v in zip(robots, self.planners.costs_from(g, rpts).tolist(), strict=True):
                rg[(r, g)] = v
            for a, v in zip(goals, self.planners.costs_from(g, gpts).tolist(), strict=True):
                gg[(a, g)] = v
        self._rg, self._gg = rg, gg

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """Cost from the robot's current position to the goal (``inf``: unreachable)."""
        if self._rg is None:
            self.refresh()
        assert self._rg is not None
        return self._rg[(robot, goal)]

    def goal_to_goal(self, a: str, b: str) -> float:
        """Cost from goal ``a`` to goal ``b``."""
        if a == b:
            return 0.0
        if self._gg is None:
            self.refresh()
        assert self._gg is not None
        return self._gg[(a, b)]

    def speed(self, robot: str) -> float:
        """The robot's speed."""
        return float(self.speeds[robot])

    def matrix(self, robots: Sequence[str], goals: Sequence[str]) -> FArr:
        """``(robots, goals)`` costs, for the record."""
        return np.array([[self.robot_to_goal(r, g) for g in goals] for r in robots])
