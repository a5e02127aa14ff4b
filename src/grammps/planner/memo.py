"""The costs the planner has fetched, and the component solutions computed from them.

:class:`CostMemo` asks the cost provider each robot-to-goal and goal-to-goal cost once per
cost version (:meth:`CostMemo.clear` when the costs change) and builds the flat problems and the
tails the solvers take from them. :class:`ComponentCache` keeps each component's last solution
with the fingerprint of the costs it was computed from, so a replan re-solves only the
components whose costs changed, warm-started from the old solution; it also keeps the last plan
of each coupled part, the whole-mission search's warm start.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from grammps.mission.metric import INF, TravelCosts
from grammps.mission.plannable import SlotRef
from grammps.planner.flat import FlatProblem
from grammps.planner.live import LComp, PartSolution

__all__ = ["ComponentCache", "CostMemo", "Entry"]

#: where each robot enters a part: the goal it stands on (None: its current position), clock
Entry = dict[str, tuple[str | None, float]]


class CostMemo:
    """Travel costs asked once each, and the flat problems built from them.

    Parameters
    ----------
    costs
        The cost provider (costs from each robot's *current* position).
    robots
        The team, in its fixed order (the rows of every problem).
    goal
        The goal of a slot.
    """

    def __init__(
        self, costs: TravelCosts, robots: Sequence[str], goal: Callable[[SlotRef], str]
    ) -> None:
        self.costs = costs
        self.robots = list(robots)
        self._goal = goal
        self._rg: dict[tuple[str, str], float] = {}
        self._gg: dict[tuple[str, str], float] = {}

    def clear(self, costs: TravelCosts | None = None) -> None:
        """Forget the fetched costs (and take a new provider, if given)."""
        if costs is not None:
            self.costs = costs
        self._rg.clear()
        self._gg.clear()

    def rg(self, r: str, g: str) -> float:
        """Robot ``r``'s cost to goal ``g``."""
        key = (r, g)
        v = self._rg.get(key)
        if v is None:
            v = float(self.costs.robot_to_goal(r, g))
            self._rg[key] = v
        return v

    def gg(self, a: str, b: str) -> float:
        """The cost from goal ``a`` to goal ``b`` (0 when they are the same)."""
        if a == b:
            return 0.0
        key = (a, b)
        v = self._gg.get(key)
        if v is None:
            v = float(self.costs.goal_to_goal(a, b))
            self._gg[key] = v
        return v

    def speed(self, r: str) -> float:
        """Robot ``r``'s speed."""
        return float(self.costs.speed(r))

    def problem(
        self,
        slots: Sequence[SlotRef],
        prec: Sequence[tuple[SlotRef, SlotRef]],
        robots_of: dict[SlotRef, list[str]],
        entry: Entry | None = None,
        release: float = 0.0,
        isolate: bool = False,
    ) -> tuple[FlatProblem, list[str]]:
        """A flat problem over ``slots``; also returns its goal names (by local index).

        ``isolate``: robots that may visit none of the slots enter at clock 0 (they are
        constants of the problem, and a late clock of theirs would flatten its makespan).
        """
        goals = list(dict.fromkeys(self._goal(s) for s in slots))
        gi = {g: k for k, g in enumerate(goals)}
        m, k = len(self.robots), len(goals)
        entry = entry or {}
        involved = {r for s in slots for r in robots_of[s]}
        # Each robot's start row holds its costs from where it enters: its current position,
        # or the goal it entered at; so every robot starts at "position -1".
        start = np.full((m, k), INF)
        for ri, r in enumerate(self.robots):
            at = entry.get(r, (None, 0.0))[0]
            if r in involved:
                for g, j in gi.items():
                    start[ri, j] = self.rg(r, g) if at is None else self.gg(at, g)
        goal = np.zeros((k, k))
        for a, i in gi.items():
            for b, j in gi.items():
                if i != j:
                    goal[i, j] = self.gg(a, b)
        idx = {s: n for n, s in enumerate(slots)}
        rix = {r: n for n, r in enumerate(self.robots)}
        p = FlatProblem(
            slot_goal=[gi[self._goal(s)] for s in slots],
            slot_robots=[[rix[r] for r in robots_of[s]] for s in slots],
            prec=[(idx[a], idx[b]) for a, b in prec if a in idx and b in idx],
            start_cost=start,
            goal_cost=goal,
            speed=np.array([self.speed(r) for r in self.robots]),
            entry_pos=[-1] * m,
            entry_clock=[
                entry.get(r, (None, 0.0))[1] if r in involved or not isolate else 0.0
                for r in self.robots
            ],
            release=release,
        )
        return p, goals

    def tails(
        self, c: LComp, entry: Entry, follow: dict[str, list[str]]
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Tails of ``c`` (slot-indexed) toward each robot's next goals: the cost from each
        slot's goal to the nearest of them, and from the robot's entry for a robot left idle
        here. Robots that take no part in ``c`` get none (they are constants of ``c``)."""
        involved = {r for rs in c.robots for r in rs}
        goals = [self._goal(ref) for ref in c.refs]
        tail = np.zeros((len(self.robots), len(goals)))
        idle = np.zeros(len(self.robots))
        rows: dict[tuple[str, ...], np.ndarray] = {}
        found = False
        for ri, r in enumerate(self.robots):
            gs = follow.get(r)
            if r not in involved or not gs:
                continue
            found = True
            key = tuple(gs)
            if key not in rows:
                rows[key] = np.array([min(self.gg(g, h) for h in gs) for g in goals])
            tail[ri] = rows[key]
            at = entry.get(r, (None, 0.0))[0]
            idle[ri] = min(self.rg(r, h) if at is None else self.gg(at, h) for h in gs)
        return (tail, idle) if found else None


class ComponentCache:
    """Solutions by key, each with the fingerprint of the costs it was computed from."""

    def __init__(self) -> None:
        #: key -> (fingerprint, solution)
        self.entries: dict[tuple[object, ...], tuple[bytes, PartSolution]] = {}
        #: the last plan of each coupled part (by its node's id): the whole search's warm start
        self.parts: dict[int, dict[str, list[SlotRef]]] = {}

    def get(self, key: tuple[object, ...]) -> tuple[bytes, PartSolution] | None:
        """The entry under ``key``, whatever its fingerprint."""
        return self.entries.get(key)

    def hit(self, key: tuple[object, ...], fingerprint: bytes) -> PartSolution | None:
        """The solution under ``key`` if it was computed from these costs."""
        e = self.entries.get(key)
        return e[1] if e is not None and e[0] == fingerprint else None

    def put(self, key: tuple[object, ...], fingerprint: bytes, sol: PartSolution) -> None:
        """Keep ``sol`` for ``key``."""
        self.entries[key] = (fingerprint, sol)

    def clear(self) -> None:
        """Forget everything (the team changed)."""
        self.entries.clear()
        self.parts.clear()
