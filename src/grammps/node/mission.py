"""What every node derives from the scenario alone, and the leader: the mission planner and the
path planners of a :class:`~grammps.sim.base.BaseStation`, resumable from a mission state.

The leader is the first robot, in the scenario's robot order, whose liveliness token is alive
and that the mission state does not name failed (:func:`leader_of`). It alone runs a
:class:`Leader`; a node that becomes leader mid-mission builds its :class:`Leader` from the
latest :class:`~grammps.intercom.messages.MissionState` it holds (:meth:`Leader.resume`):
completed visits and failures are replayed into a new mission planner in the order they
happened, arrivals already taken in stay taken in, and the next plan goes out at once.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from grammps.errors import InputError
from grammps.intercom.mapping import SharedMap
from grammps.intercom.messages import ArcSet, MissionState, PathCosts, Pose
from grammps.intercom.transport import Transport
from grammps.mission.ast import Mission
from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.node.hosting import HostedCosts
from grammps.node.placement import failure_order, place
from grammps.paths.grid import GridMap
from grammps.paths.provider import CostProvider, GridCostProvider
from grammps.planner import PlannerParams
from grammps.sim.base import BaseStation
from grammps.sim.loop import goal_positions, robot_speeds, start_positions
from grammps.sim.scenario import SimParams, SimRobotSpec, SimScenario

__all__ = [
    "CLAIM_WINDOW",
    "MEMBER_EVENTS",
    "Leader",
    "LeaderWitness",
    "MissionContext",
    "leader_of",
    "newer",
    "quorum",
    "state_publishers",
]

#: the events a member logs of itself (its robot's, its node's view): every other kind is the
#: leader's word (plans, assignments, visits credited, failures, amendments, answers to
#: operators) and an observer records it only from the robot it believes leads
MEMBER_EVENTS: Final = frozenset(
    {
        "failed_by_leader", "rejoined", "robot_back", "resign", "cut_off", "link_back", "lag",
        "stalled", "collision", "too_close", "obstacle_appeared", "robot_trapped", "stop",
        "resume", "scheduled_failure",
    }
)  # fmt: skip
#: member events whose ``robot`` names another robot than their sender (what it saw)
ABOUT_OTHERS: Final = frozenset({"robot_back"})

#: wall seconds a robot's own word keeps its claim to lead fresh for an observer: a leader
#: repeats its mission state every second (and a robot about to lead its starting state)
CLAIM_WINDOW: Final = 2.5


def leader_of(order: Sequence[str], alive: Iterable[str], failed: Iterable[str]) -> str | None:
    """The first robot of ``order`` that is alive and not failed (None: nobody).

    >>> leader_of(["R1", "R2", "R3"], {"R2", "R3"}, set())
    'R2'
    >>> leader_of(["R1", "R2", "R3"], {"R1", "R2"}, {"R1"})
    'R2'
    """
    up, down = set(alive), set(failed)
    return next((r for r in order if r in up and r not in down), None)


def quorum(order: Sequence[str], alive: Iterable[str], failed: Iterable[str]) -> bool:
    """Whether the robots ``alive`` (as one node sees them, itself included) may hold the lead:
    more than half of the robots not ``failed``, or any of them when at most two are left (one
    of two cannot tell the other's death from its own link's loss; the mission goes on).

    A node that sees no quorum is *cut off*: it does not lead, finishes its current visit,
    then stops and waits.

    >>> quorum(["R1", "R2", "R3"], {"R2", "R3"}, set())
    True
    >>> quorum(["R1", "R2", "R3"], {"R3"}, set())
    False
    >>> quorum(["R1", "R2", "R3"], {"R3"}, {"R1"})
    True
    """
    members = [r for r in order if r not in set(failed)]
    seen = len(set(alive) & set(members))
    return seen >= 1 and (len(members) <= 2 or 2 * seen > len(members))


def state_publishers(
    order: Sequence[str],
    alive: Iterable[str],
    current: MissionState | None,
    lost: Iterable[str] = (),
) -> set[str]:
    """Whose mission states are taken: the one elected from the robots ``alive`` (those the
    ``current`` state names failed left out) and the ``current`` state's leader, while it is
    not failed or ``lost`` (they differ while a new leader's first state is on its way). Any
    other member's state is refused, whatever term it claims.

    >>> st = MissionState("R1", 0.0, term=1, leader="R1", status="running")
    >>> sorted(state_publishers(["R1", "R2"], {"R1", "R2"}, st))
    ['R1']
    >>> sorted(state_publishers(["R1", "R2"], {"R2"}, st))
    ['R1', 'R2']
    >>> sorted(state_publishers(["R1", "R2"], {"R2"}, st, lost={"R1"}))
    ['R2']
    """
    failed = set(current.failed) if current is not None else set()
    out = set()
    elected = leader_of(order, alive, failed)
    if elected is not None:
        out.add(elected)
    if current is not None and current.leader not in set(lost) | failed:
        out.add(current.leader)
    return out


def newer(state: MissionState, than: MissionState | None) -> bool:
    """Whether ``state`` supersedes ``than``: a later term, or the same term's later revision.

    >>> a = MissionState("R1", 0.0, term=1, revision=5, leader="R1")
    >>> newer(MissionState("R2", 0.0, term=2, revision=1, leader="R2"), a)
    True
    >>> newer(MissionState("R1", 0.0, term=1, revision=5, leader="R1"), a)
    False
    """
    return than is None or (state.term, state.revision) > (than.term, than.revision)


class LeaderWitness:
    """Whose mission states an observer believes when it holds none it can build on: a
    console or a recorder joining mid-mission (always), a node before its first state.

    No single member can make it believe that it leads. A member's mission states are its own
    *claim* to lead; the witness keeps each member's newest one and believes the **first
    robot, in the scenario's order, whose token is alive and that is not silent** — silent
    meaning that its token has been seen for :data:`CLAIM_WINDOW` seconds and it has claimed
    nothing for as long. The real leader repeats its state every second (and the robot about
    to lead at the start repeats a ``starting`` state while it waits for the others), so a
    member after it in the order that claims to lead, whatever term it names, is never
    believed while the leader is up; a robot that does not lead (failed, or resigned) falls
    silent, and the one after it is believed. Terms are not compared across members: a claim
    of a later term proves nothing.

    Examples
    --------
    >>> w = LeaderWitness(["R1", "R2"])
    >>> appeared = {"R1": 0.0, "R2": 0.0}.get
    >>> w.heard(MissionState("R2", 1.0, term=5000, leader="R2", status="running"), 0.5)
    >>> w.leader({"R1", "R2"}, appeared, 1.0), w.state({"R1", "R2"}, appeared, 1.0)
    ('R1', None)
    >>> w.heard(MissionState("R1", 1.0, term=1, leader="R1", status="running"), 2.0)
    >>> w.state({"R1", "R2"}, appeared, 4.0).term
    1
    >>> w.heard(MissionState("R2", 8.0, term=2, leader="R2", status="running"), 8.0)
    >>> w.leader({"R1", "R2"}, appeared, 9.0)  # R1 silent since 2.0: R2 is believed
    'R2'
    """

    def __init__(self, order: Sequence[str], window: float = CLAIM_WINDOW) -> None:
        self.order = tuple(order)
        self.window = window
        self._claimed: dict[str, float] = {}
        self._latest: dict[str, MissionState] = {}

    def heard(self, state: MissionState, now: float) -> None:
        """``state`` arrived at wall time ``now`` (its sender's claim; a ``starting`` state is
        a claim only)."""
        self._claimed[state.sender] = now
        if state.status != "starting" and newer(state, self._latest.get(state.sender)):
            self._latest[state.sender] = state

    def forget(self, robot: str) -> None:
        """``robot``'s token went: what it claimed is void (back, it must claim anew)."""
        self._claimed.pop(robot, None)
        self._latest.pop(robot, None)

    def leader(
        self, alive: Iterable[str], appeared: Callable[[str], float | None], now: float
    ) -> str | None:
        """The robot believed to lead (None: nobody alive that is not silent); ``appeared``
        gives when a robot's token was last seen appearing (wall seconds)."""
        up = set(alive)
        for r in self.order:
            if r not in up:
                continue
            seen = appeared(r)
            since = max(-math.inf if seen is None else seen, self._claimed.get(r, -math.inf))
            if now - since < self.window:
                return r
        return None

    def state(
        self, alive: Iterable[str], appeared: Callable[[str], float | None], now: float
    ) -> MissionState | None:
        """The believed leader's newest mission state (None: none yet)."""
        r = self.leader(alive, appeared, now)
        return None if r is None else self._latest.get(r)


@dataclass(frozen=True)
class MissionContext:
    """The mission as every node reads it from the scenario.

    Parameters
    ----------
    scenario
        The scenario (seed and step options applied).
    mission
        Its parsed mission.
    order
        The robots in priority order (the leader order, and the stop-and-wait priorities).
    """

    scenario: SimScenario
    mission: Mission
    order: tuple[str, ...]

    @classmethod
    def of(cls, scenario: SimScenario) -> MissionContext:
        """Read the mission of ``scenario``.

        Raises
        ------
        InputError
            The scenario has no mission.
        """
        sc = scenario
        if sc.mission is None:
            raise InputError(f"{sc.name}: the scenario has no mission")
        mission = parse_mission(
            sc.mission, robots=sc.robot_names, goals=sc.goal_names, source="scenario mission"
        )
        idx = sorted(
            range(len(sc.robots)),
            key=lambda i: (sc.robots[i].priority if sc.robots[i].priority is not None else i, i),
        )
        return cls(sc, mission, tuple(sc.robots[i].name for i in idx))

    @property
    def params(self) -> SimParams:
        """The simulation parameters."""
        return self.scenario.sim

    @property
    def specs(self) -> dict[str, SimRobotSpec]:
        """Robot name -> its spec."""
        return {s.name: s for s in self.scenario.robots}

    @property
    def goals(self) -> dict[str, tuple[float, float]]:
        """Goal name -> position."""
        return goal_positions(self.scenario)

    @property
    def tolerance(self) -> dict[str, float]:
        """Goal name -> how close counts as there."""
        p = self.params
        return {g.name: g.tolerance or p.goal_tolerance for g in self.scenario.goals}

    @property
    def compute(self) -> dict[str, float]:
        """Robot -> its declared ``compute``, in the robot order."""
        specs = self.specs
        return {r: specs[r].compute for r in self.order}

    def placement(self, state: MissionState | None) -> dict[str, str]:
        """Goal -> the robot hosting its path planner under ``state`` (None: nobody failed), as
        every node computes it (:func:`~grammps.node.placement.place`; the failures in the
        order they happened, :func:`~grammps.node.placement.failure_order`)."""
        failed = [] if state is None else failure_order(state.failed, state.failed_times)
        return place(self.scenario.goal_names, self.compute, failed)

    @property
    def metric(self) -> Metric:
        """The mission's metric."""
        sc = self.scenario
        return Metric.parse(sc.metric) if sc.metric else Metric()


def _visit(v: Sequence[Any]) -> tuple[str, str, float]:
    return (str(v[0]), str(v[1]), float(v[2]))


class Leader:
    """The mission planner and path planners while this node leads.

    Parameters
    ----------
    ctx
        The mission.
    name
        This node's robot (the sender of what the leader publishes).
    link
        The leader's transport (it publishes as ``name``).
    shared
        This node's shared map (the base station applies map changes to it from now on).
    term, start, scale
        The leader's term, the start instant (UNIX seconds) and the time scale.
    """

    def __init__(
        self,
        ctx: MissionContext,
        name: str,
        link: Transport,
        shared: SharedMap,
        *,
        term: int,
        start: float,
        scale: float,
    ) -> None:
        self.ctx = ctx
        self.name = name
        self.link = link
        self.term = term
        self.start = start
        self.scale = scale
        p = ctx.params
        sc = ctx.scenario
        self.base = BaseStation(
            ctx.mission,
            sc.mission or "",
            list(ctx.order),
            robot_speeds(sc),
            ctx.goals,
            start_positions(sc),
            link,
            shared,
            ctx.metric,
            PlannerParams(time_limit=p.plan_time_limit, seed=sc.seed),
            goal_tolerance=ctx.tolerance,
            cost_factory=self._costs,
        )
        #: the travel costs the mission planner plans on: the hosts' tables (made by setup)
        self.hosted: HostedCosts | None = None
        self._placed: tuple[tuple[str, ...], dict[str, str]] | None = None
        self.revision = 0
        self.status = "running"
        self.end_time: float | None = None
        self.leaders: list[list[Any]] = []
        self.failed_times: dict[str, float] = {}
        self.acked: list[tuple[str, str, float]] = []
        self._acked_set: set[tuple[str, str, float]] = set()
        self._last_content: tuple[Any, ...] | None = None
        self._idle_since: float | None = None
        self.events: list[dict[str, Any]] = []
        #: failed robots whose liveliness token went (they rejoin when it comes back)
        self.lost_robots: set[str] = set()
        #: the mission in force (the scenario's, or the last amendment's text), since when and
        #: from which visit on; the goals amendments brought; the scheduled amendments applied
        self.mission_text = sc.mission or ""
        self.mission_since = 0.0
        self.mission_from = 0
        self.added_goals: dict[str, tuple[float, float]] = {}
        self.scheduled = 0
        self._schedule = [(i, sc.amendments[i]) for i in sc.amendment_order()]
        self._remaining_key: tuple[Any, ...] | None = None
        self._remaining_text = ""

    # -- the path planners' costs ------------------------------------------------------------

    def _costs(
        self,
        grid: GridMap,
        goals: Mapping[str, tuple[float, float]],
        robots: Mapping[str, tuple[float, float]],
        speeds: Mapping[str, float],
    ) -> CostProvider:
        """The base station's costs: the hosts' tables around this node's own planners."""
        self.hosted = HostedCosts(
            GridCostProvider(grid, goals, robots, speeds),
            self.host_of,
            self.failure_order,
            counts=self.hosted.counts if self.hosted is not None else None,
        )
        return self.hosted

    def failure_order(self) -> tuple[str, ...]:
        """The failed robots in the order they failed (the placement's input)."""
        failed = [r for r in self.ctx.order if r in self.base.failed]
        times = [float(self.failed_times.get(r, math.inf)) for r in failed]
        return tuple(failure_order(failed, times))

    def placement(self) -> dict[str, str]:
        """Goal -> its host under the current failures."""
        key = self.failure_order()
        if self._placed is None or self._placed[0] != key:
            self._placed = (key, place(self.ctx.scenario.goal_names, self.ctx.compute, key))
        return self._placed[1]

    def host_of(self, goal: str) -> str | None:
        """The robot whose table prices ``goal`` now."""
        return self.placement().get(goal)

    def take_costs(self, m: PathCosts) -> int:
        """A host's table (those of its goals it hosts now are taken in); how many goals."""
        return self.hosted.take(m) if self.hosted is not None else 0

    # -- life cycle ------------------------------------------------------------------------

    def setup(
        self,
        t: float,
        *,
        arcs: dict[str, ArcSet],
        poses: dict[str, Pose],
        state: MissionState | None,
        lost: Iterable[str] = (),
    ) -> None:
        """Build the planners; resume from ``state`` (None: the mission starts); fail the
        robots ``lost`` (gone from liveliness); make and send the first plan.

        Raises
        ------
        InputError
            The scenario cannot be planned (a goal inside an obstacle).
        """
        base = self.base
        try:
            base.setup()
        except ValueError as exc:
            raise InputError(f"{self.ctx.scenario.name}: {exc}") from None
        for a in arcs.values():
            base.take_arcs(a)
        for p in poses.values():
            base.take_pose(p)
        if state is not None:
            self._resume(state)
        again = state is not None and state.leader == self.name  # the same leader, rebuilt
        if not again:
            self.leaders.append([self.name, round(t, 3)])
            self.events.append(
                {
                    "event": "leader",
                    "time": round(t, 3),
                    "robot": self.name,
                    "term": self.term,
                    "from": state.leader if state is not None else None,
                }
            )
        for r in lost:
            self.lost(r, t, replan=False)
        reason = "start" if state is None else "rejoin" if again else "leader_change"
        base.replan(t, reason)

    def rejoined(self, state: MissionState, robot: str) -> MissionState:
        """``state`` (this leader's current one) with ``robot``, failed because its token
        went, back in the mission: what a rebuilt leader resumes from (:meth:`setup`)."""
        keep = [i for i, r in enumerate(state.failed) if r != robot]
        self.events.append({"event": "robot_rejoined", "time": state.time, "robot": robot})
        return dataclasses.replace(
            state,
            failed=[state.failed[i] for i in keep],
            failed_times=[state.failed_times[i] for i in keep],
            lost=[r for r in state.lost if r != robot],
        )

    def _resume(self, state: MissionState) -> None:
        """Replay ``state`` into the new mission planner (the amended mission from the visit
        it took effect at, when it was amended)."""
        failures = [
            (str(r), float(ft)) for r, ft in zip(state.failed, state.failed_times, strict=True)
        ]
        amended = (
            state.mission_since > 0
            or state.mission_from > 0
            or state.scheduled > 0
            or bool(state.added_goals)
            or state.mission != (self.ctx.scenario.mission or "")
        )
        added = {g: (float(xy[0]), float(xy[1])) for g, xy in state.added_goals.items()}
        self.base.restore(
            [_visit(v) for v in state.visits],
            failures,
            state.plan,
            state.assigned,
            state.holding,
            state.replans,
            amendment=(state.mission_since, state.mission_from, state.mission, added)
            if amended
            else None,
        )
        if amended:
            self.mission_text, self.mission_since = state.mission, state.mission_since
            self.mission_from, self.added_goals = state.mission_from, added
        self.scheduled = state.scheduled
        self.failed_times.update(failures)
        self.lost_robots = set(state.lost) & self.base.failed
        self.acked = [_visit(a) for a in state.acked]
        self._acked_set = set(self.acked)
        self.leaders = [list(x) for x in state.leaders]
        self.revision = 0

    # -- inputs ------------------------------------------------------------------------------

    def arrival(self, robot: str, goal: str, t: float) -> bool:
        """A robot's (possibly repeated) goal arrival; whether it was new."""
        key = (robot, goal, round(float(t), 6))
        if key in self._acked_set or self.status != "running" or robot in self.base.failed:
            return False  # a failed robot's arrival waits (unacknowledged) until it rejoins
        self._acked_set.add(key)
        self.acked.append(key)
        self.base.arrival(robot, goal, t)
        return True

    def lost(
        self, robot: str, t: float, *, replan: bool = True, detected: float | None = None
    ) -> None:
        """``robot``'s liveliness token is gone: it is failed and its goals re-planned.

        ``detected``: when the token's drop reached this process (UNIX seconds; the event's
        ``detected``)."""
        base = self.base
        if robot in base.failed or robot not in self.ctx.order or self.status != "running":
            return  # after the end, nodes leave: that is no failure
        e: dict[str, Any] = {"event": "robot_lost", "time": round(t, 3), "robot": robot}
        if detected is not None:
            e["detected"] = round(detected, 6)
        self.events.append(e)
        self.failed_times[robot] = t
        self.lost_robots.add(robot)
        base.fail(robot, t, replan=replan)

    def failed_status(self, robot: str, t: float) -> None:
        """Record when a robot reported its own failure (the base station fails it; it does
        not rejoin)."""
        self.failed_times.setdefault(robot, t)
        self.lost_robots.discard(robot)

    # -- cycles -----------------------------------------------------------------------------

    def path_tick(self, t: float) -> None:
        """The path planners' cycle."""
        before = self.base.map_cells_changed
        self.base.path_tick(t)
        if self.base.map_cells_changed > before:
            self.events.append(
                {
                    "event": "map_update",
                    "time": round(t, 3),
                    "cells": self.base.map_cells_changed - before,
                }
            )

    def mission_tick(self, t: float) -> None:
        """The mission planner's cycle."""
        self.base.mission_tick(t)

    def amend(
        self,
        text: str,
        goals: Mapping[str, tuple[float, float]],
        t: float,
        *,
        source: str = "<mission>",
    ) -> bool:
        """The mission is amended at ``t`` (:meth:`~grammps.sim.base.BaseStation.amend`):
        ``text`` replaces what is left, with the new ``goals``; whether it was taken (a refusal
        is an ``amendment_refused`` event and changes nothing). The mission state carries it."""
        if self.status != "running":
            return False
        tol = {g: self.ctx.params.goal_tolerance for g in goals}
        before = len(self.base.reached)
        if not self.base.amend(text, goals, t, tol, source=source):
            return False
        self.mission_text, self.mission_since, self.mission_from = text, t, before
        for g, xy in goals.items():
            if g not in self.ctx.goals:
                self.added_goals[g] = (float(xy[0]), float(xy[1]))
        return True

    def amend_tick(self, t: float) -> None:
        """Apply the scenario's scheduled amendments that are due by ``t``."""
        while self.scheduled < len(self._schedule) and self._schedule[self.scheduled][1].time <= t:
            k, a = self._schedule[self.scheduled]
            self.scheduled += 1
            self.amend(
                a.mission,
                {g.name: (g.position[0], g.position[1]) for g in a.goals},
                t,
                source=f"amendments.{k}.mission",
            )

    def check_end(self, t: float) -> None:
        """Whether the mission is over: complete, or nothing more can be done, or time is up."""
        if self.status != "running":
            return
        base, p = self.base, self.ctx.params
        if base.complete_time is not None:
            self.status, self.end_time = "complete", base.complete_time
            return
        alive = [r for r in self.ctx.order if r not in base.failed]
        idle = all(base.assigned.get(r) is None for r in alive) and not base.waiting
        to_come = self.scheduled < len(self._schedule) and bool(alive)
        if idle and not to_come:  # an amendment to come may bring work
            if self._idle_since is None:
                self._idle_since = t
            elif t - self._idle_since >= p.mission_period + p.dt:
                self.status, self.end_time = "incomplete", t
                return
        else:
            self._idle_since = None
        if t >= p.max_time - 1e-9:
            self.status, self.end_time = "incomplete", t

    def drain_events(self) -> list[dict[str, Any]]:
        """The events since the last call (the base station's and the leader's own)."""
        out = list(self.base.events) + self.events
        self.base.events.clear()
        self.events = []
        return out

    # -- the state --------------------------------------------------------------------------

    def state(self, t: float) -> MissionState | None:
        """The mission state when it changed since the last call (a new revision), else None."""
        base = self.base
        plan = base.last_plan
        unreachable = list(dict.fromkeys(u.goal for u in plan.unreachable)) if plan else []
        failed = [r for r in self.ctx.order if r in base.failed]
        content = (
            tuple((str(v["robot"]), str(v["goal"]), float(v["time"])) for v in base.reached),  # type: ignore[arg-type]
            tuple(failed),
            tuple(sorted(self.lost_robots)),
            tuple((r, tuple(rt)) for r, rt in sorted(base.routes.items())),
            tuple(sorted((r, g or "") for r, g in base.assigned.items())),
            tuple(sorted(base.holding.items())),
            len(self.acked),
            len(self.leaders),
            self.status,
            tuple(unreachable),
            self.mission_text,
            self.scheduled,
            tuple(sorted(self.added_goals)),
            None if plan is None else plan.cost,
        )
        if content == self._last_content:
            return None
        self._last_content = content
        self.revision += 1
        return self.current(t)

    def current(self, t: float) -> MissionState:
        """The mission state now (at the current revision)."""
        base = self.base
        plan = base.last_plan
        unreachable = list(dict.fromkeys(u.goal for u in plan.unreachable)) if plan else []
        failed = [r for r in self.ctx.order if r in base.failed]
        return MissionState(
            self.name,
            max(0.0, t),
            term=self.term,
            revision=self.revision,
            leader=self.name,
            start=self.start,
            scale=self.scale,
            mission=self.mission_text,
            visits=[
                [str(v["robot"]), str(v["goal"]), float(v["time"])]  # type: ignore[arg-type]
                for v in base.reached
            ],
            failed=failed,
            failed_times=[float(self.failed_times.get(r, t)) for r in failed],
            lost=[r for r in failed if r in self.lost_robots],
            plan={r: list(base.routes.get(r, [])) for r in self.ctx.order},
            assigned={r: base.assigned.get(r) for r in self.ctx.order},
            holding={r: g for r, g in base.holding.items() if r in self.ctx.order},
            acked=[list(a) for a in self.acked],
            leaders=[list(x) for x in self.leaders],
            status=self.status,
            end_time=self.end_time,
            unreachable=unreachable,
            replans=base.replans,
            mission_since=self.mission_since,
            mission_from=self.mission_from,
            added_goals={g: [xy[0], xy[1]] for g, xy in self.added_goals.items()},
            scheduled=self.scheduled,
            remaining=self._remaining(),
            cost=(
                float(plan.cost)
                if plan is not None and plan.cost is not None and math.isfinite(plan.cost)
                else None
            ),
        )

    def _remaining(self) -> str:
        """What is left of the mission as text (computed again only when it moved on)."""
        base = self.base
        key = (base.replans, len(base.reached), len(base.failed), self.mission_text)
        if self._remaining_key != key and base.planner is not None:
            self._remaining_key = key
            self._remaining_text = base.planner.remaining_mission() or ""
        return self._remaining_text

    def fail(self, robot: str, t: float) -> bool:
        """The operator fails ``robot`` where it stands (it does not rejoin); whether it was
        taken (not an unknown, already failed robot, or a mission over)."""
        if robot not in self.ctx.order or robot in self.base.failed or self.status != "running":
            return False
        self.failed_times[robot] = t
        self.base.fail(robot, t)
        return True


def finite_or_none(x: float) -> float | None:
    """``x`` when finite, else None."""
    return x if math.isfinite(x) else None
