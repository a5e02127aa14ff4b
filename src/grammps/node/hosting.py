"""The path planners a node hosts, and the leader's travel costs from the tables they publish.

Every node hosts the path planners of the goals the placement
(:meth:`~grammps.node.mission.MissionContext.placement`) gives it under its latest mission
state, on its own replica of the shared map (:class:`PlannerHost`). At the node's host cycle
(half a mission period), after a change (the map, a robot's cell, the goals it hosts) or
after :data:`REPEAT` seconds of mission time, it publishes their costs as a
:class:`~grammps.intercom.messages.PathCosts` on the reliable topic ``costs``: for each hosted
goal the cost to it from every robot and from every goal.

The leader plans on those tables (:class:`HostedCosts`): a goal's costs come from the table of
the robot that hosts it under the leader's current failures; a goal with no such table yet (at
the start, or just after its host failed, until the new host's first table arrives) is priced
by the leader's own planner of that goal. The votes and the give-way paths stay on the leader
(they need the goal's planner next to the robot's latest pose).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from grammps.intercom.mapping import SharedMap
from grammps.intercom.messages import MissionState, PathCosts
from grammps.paths.grid import Changes, GridMap
from grammps.paths.planner import PathPlanner
from grammps.paths.provider import CostProvider, GridCostProvider
from grammps.sim.loop import robot_speeds, start_positions

from .placement import failure_order, hosted

if TYPE_CHECKING:
    from .mission import MissionContext

__all__ = ["BATCH", "REPEAT", "HostedCosts", "PlannerHost"]

Point = tuple[float, float]

#: mission seconds between two repeats of an unchanged table (a new leader gets it)
REPEAT = 2.0
#: most costs in one table message (each about 20 bytes on the wire: well under the body limit)
BATCH = 20_000


def _wire(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class PlannerHost:
    """The path planners of one node's goals, on its shared-map replica.

    Parameters
    ----------
    ctx
        The mission.
    name
        This node's robot (the host; the tables' sender).
    shared
        This node's replica of the shared map (read only: the node or its leader applies the
        map changes to it; the host follows by comparing the costs).
    """

    def __init__(self, ctx: MissionContext, name: str, shared: SharedMap) -> None:
        self.ctx = ctx
        self.name = name
        self.shared = shared
        #: the goals hosted now, in goal order
        self.goals: list[str] = []
        self._costs: GridCostProvider | None = None
        self._seen: np.ndarray | None = None
        self._sent: tuple[int, tuple[str, ...]] | None = None
        self._next = 0.0
        self._version = 0
        self._placed: tuple[tuple[str, ...], list[str]] | None = None

    @property
    def costs(self) -> GridCostProvider | None:
        """The planners (None until this node hosts a goal)."""
        return self._costs

    def placed(self, state: MissionState | None) -> list[str]:
        """The goals the placement gives this node under ``state``, in goal order."""
        key = () if state is None else tuple(failure_order(state.failed, state.failed_times))
        if self._placed is None or self._placed[0] != key:
            self._placed = (key, hosted(self.ctx.placement(state), self.name))
        return self._placed[1]

    def moved(self, state: MissionState | None) -> bool:
        """Whether the goals placed here under ``state`` are not the ones hosted now."""
        return self.placed(state) != self.goals

    def _follow_map(self) -> None:
        """Bring the planners to the shared map as it stands."""
        now = self.shared.costs
        if self._costs is None or self._seen is None:
            self._costs = GridCostProvider(
                GridMap(now, self.shared.origin, self.shared.resolution),
                self.ctx.goals,
                start_positions(self.ctx.scenario),
                robot_speeds(self.ctx.scenario),
            )
            self._seen = now.copy()
            return
        rows, cols = np.nonzero(now != self._seen)
        if rows.size:
            self._costs.apply(Changes(np.stack([rows, cols], axis=1), now[rows, cols]))
            self._seen[rows, cols] = now[rows, cols]

    def tick(
        self, t: float, state: MissionState | None, positions: Mapping[str, Point]
    ) -> list[PathCosts]:
        """The host's cycle at mission time ``t``: the goals placed here under ``state``,
        their planners brought to the map and the robots' ``positions``; the tables to
        publish (none: nothing new, and not time to repeat; several when one would exceed
        :data:`BATCH` costs)."""
        mine = self.placed(state)
        self.goals = mine
        if not mine:
            self._sent = None
            return []
        self._follow_map()
        costs = self._costs
        assert costs is not None
        for r, xy in positions.items():
            if r in self.ctx.specs:
                costs.set_robot_position(r, xy)
        key = (costs.version, tuple(mine))
        if key == self._sent and t < self._next:
            return []
        self._sent, self._next = key, t + REPEAT
        robots = list(self.ctx.order)
        goals = list(self.ctx.goals)
        per = max(1, BATCH // max(1, len(robots) + len(goals)))
        out = []
        for i in range(0, len(mine), per):
            part = mine[i : i + per]
            self._version += 1
            out.append(
                PathCosts(
                    self.name,
                    max(0.0, t),
                    version=self._version,
                    robots=robots,
                    goals=goals,
                    hosted=part,
                    robot_costs=[[_wire(costs.robot_to_goal(r, g)) for r in robots] for g in part],
                    goal_costs=[[_wire(costs.goal_to_goal(a, g)) for a in goals] for g in part],
                )
            )
        return out


class HostedCosts:
    """The leader's travel costs: the hosts' tables, its own planners where none holds.

    A :class:`~grammps.paths.provider.CostProvider` around ``inner`` (the leader's planners,
    which still give the votes, paths and the map). ``owner(goal)`` names the robot whose table
    prices ``goal`` now (the placement under the leader's failures; None: nobody); ``key()``
    changes whenever the placement may have (then :attr:`version` increases).

    :attr:`counts` (shared with the provider it replaces, ``counts``) tells how the mission
    planner's costs were answered: ``table`` (from a host's table), ``own`` (the leader's own
    planner), and ``taken:<host>`` (goals priced by each host's tables taken in).
    """

    def __init__(
        self,
        inner: CostProvider,
        owner: Callable[[str], str | None],
        key: Callable[[], Hashable] = lambda: None,
        counts: dict[str, int] | None = None,
    ) -> None:
        self.inner = inner
        self.owner = owner
        self.counts: dict[str, int] = counts if counts is not None else {"table": 0, "own": 0}
        self._key_of = key
        self._key = key()
        self._tables: dict[str, tuple[str, dict[str, float | None], dict[str, float | None]]] = {}
        self._bump = 0

    def take(self, m: PathCosts) -> int:
        """Take in a host's table; how many goals it priced (those ``m.sender`` hosts)."""
        n = 0
        for g, (from_robots, from_goals) in m.table().items():
            if self.owner(g) != m.sender:
                continue
            self._tables[g] = (m.sender, from_robots, from_goals)
            n += 1
        if n:
            self._bump += 1
            key = f"taken:{m.sender}"
            self.counts[key] = self.counts.get(key, 0) + n
        return n

    def _table(self, goal: str) -> tuple[dict[str, float | None], dict[str, float | None]] | None:
        hit = self._tables.get(goal)
        if hit is None or self.owner(goal) != hit[0]:
            return None
        return hit[1], hit[2]

    def from_table(self, goal: str) -> bool:
        """Whether ``goal`` is priced by its host's table now."""
        return self._table(goal) is not None

    # -- TravelCosts ------------------------------------------------------------------------

    @property
    def version(self) -> int:
        """Increases whenever any cost may have changed (the leader's map, a table, the
        placement)."""
        k = self._key_of()
        if k != self._key:
            self._key = k
            self._bump += 1
        return self.inner.version + self._bump

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """From the goal's host's table, else from the leader's own planner."""
        tab = self._table(goal)
        if tab is not None and robot in tab[0]:
            self.counts["table"] += 1
            v = tab[0][robot]
            return math.inf if v is None else float(v)
        self.counts["own"] += 1
        return self.inner.robot_to_goal(robot, goal)

    def goal_to_goal(self, a: str, b: str) -> float:
        """From ``b``'s host's table, else from the leader's own planner."""
        if a == b:
            return 0.0
        tab = self._table(b)
        if tab is not None and a in tab[1]:
            self.counts["table"] += 1
            v = tab[1][a]
            return math.inf if v is None else float(v)
        self.counts["own"] += 1
        return self.inner.goal_to_goal(a, b)

    def speed(self, robot: str) -> float:
        """The robot's speed."""
        return self.inner.speed(robot)

    # -- the rest of CostProvider: the leader's own planners ----------------------------------

    @property
    def grid(self) -> GridMap:
        """The leader's map."""
        return self.inner.grid

    def planner(self, goal: str) -> PathPlanner:
        """The leader's planner of ``goal`` (votes, paths)."""
        return self.inner.planner(goal)

    def robot_path(self, robot: str, goal: str) -> list[tuple[int, int]]:
        """A path on the leader's planner of ``goal``."""
        return self.inner.robot_path(robot, goal)

    def settle(self) -> None:
        """Nothing to search for the goals priced by tables; the leader's own for the rest."""
        robots = self.owner_robots()
        for g in self.goals():
            if not self.from_table(g) and robots:
                self.inner.robot_to_goal(robots[0], g)  # the goal's search, as settle would

    def goals(self) -> list[str]:
        """The goals (the inner provider's, when it lists them)."""
        gs = getattr(self.inner, "goals", {})
        return list(gs)

    def owner_robots(self) -> list[str]:
        """The robots (the inner provider's, when it lists them)."""
        rs = getattr(self.inner, "robots", {})
        return list(rs)

    def apply(self, changes: Changes) -> None:
        """Apply a change list to the leader's planners."""
        self.inner.apply(changes)

    def set_robot_position(self, robot: str, xy: Point) -> None:
        """Move a robot on the leader's planners."""
        self.inner.set_robot_position(robot, xy)

    def set_goal_position(self, goal: str, xy: Point) -> None:
        """Move a goal on the leader's planners."""
        self.inner.set_goal_position(goal, xy)

    def set_speed(self, robot: str, speed: float) -> None:
        """Change a robot's speed on the leader's planners."""
        self.inner.set_speed(robot, speed)
