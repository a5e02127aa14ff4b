"""The base station: the mission planner and the path planners, on their own clocks.

The base hears everything the robots send (map updates, poses, arc sets, arrivals, failures)
over the transport and answers with assignments (mission planner) and votes (path planners).

* Path planner cycle (:meth:`BaseStation.path_tick`): apply the cost change lists that came in,
  vote on each driving robot's arcs for the goal it is sent to, retry visits that had to wait.
  The path planners are a :class:`~grammps.paths.provider.CostProvider` made by the
  station's cost provider factory (default: a :class:`grammps.paths.provider.GridCostProvider`,
  one D* Lite per goal): it gives the mission planner its costs, and its planners give the
  votes (:func:`grammps.paths.votes.arc_votes`).
* Mission planner cycle (:meth:`BaseStation.mission_tick`): replan with the current costs from
  where the robots are. Reached goals were pruned when reached; a failure replans at once.
* Plan adoption hysteresis (:meth:`BaseStation.replan`): a new plan that only trades or
  reorders the visits of the routes being driven is adopted only when it beats keeping them
  (priced by the mission planner under the new costs) by a margin, so that goals are not traded back
  and forth as the costs shift a little; a failure, a change in what is reachable, or routes
  that became infeasible adopt the new plan at once.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from grammps.errors import InputError
from grammps.intercom.mapping import SharedMap
from grammps.intercom.messages import (
    ArcSet,
    Assignment,
    ClearFootprint,
    GoalArrival,
    MapUpdate,
    Message,
    Pose,
    RobotStatus,
    Votes,
)
from grammps.intercom.transport import Transport
from grammps.mission.ast import Mission, goals_of
from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.mission.plannable import SlotRef
from grammps.paths.grid import Cell, Changes, GridMap, Point
from grammps.paths.planner import PathPlanner
from grammps.paths.provider import CostProvider, CostProviderFactory, GridCostProvider
from grammps.paths.votes import arc_votes
from grammps.planner import Event, EventKind, MissionPlanner, Plan, PlannerParams
from grammps.sim.navigator import body_cells
from grammps.sim.scenario import SimParams

__all__ = ["BaseStation", "route_changes"]

FArr = npt.NDArray[np.float64]
BArr = npt.NDArray[np.bool_]


def route_changes(
    before: dict[str, list[str]], after: dict[str, list[str]], failed: set[str], t: float
) -> list[dict[str, object]]:
    """Events for how a new plan differs from the routes being driven.

    ``trade``: a goal moved from one working robot to another; ``takeover``: a failed robot's
    goal went to another; ``reorder``: a robot keeps goals but visits them in another order.

    >>> ev = route_changes({"R1": ["G1", "G2"]}, {"R1": ["G2", "G1"]}, set(), 0.0)
    >>> ev[0]["event"], ev[0]["after"]
    ('reorder', ['G2', 'G1'])
    """
    events: list[dict[str, object]] = []
    owner = {g: r for r, rt in before.items() for g in rt}
    for r, rt in after.items():
        for g in dict.fromkeys(rt):
            prev = owner.get(g)
            if prev is not None and prev != r and g not in before.get(r, []):
                kind = "takeover" if prev in failed else "trade"
                events.append({"event": kind, "time": t, "goal": g, "from": prev, "to": r})
    for r, rt in after.items():
        old = before.get(r, [])
        common = [g for g in rt if g in old]
        old_common = [g for g in old if g in rt]
        if len(common) >= 2 and common != old_common:
            events.append(
                {"event": "reorder", "time": t, "robot": r, "before": old_common, "after": common}
            )
    return events


class BaseStation:
    """Mission planner and path planners (a Behaviour: ``setup``, ticks, ``shutdown``).

    Parameters
    ----------
    mission
        The mission.
    mission_text
        Its text (for the record).
    robots
        Robot names (the whole team, in priority order).
    speeds
        Robot name -> speed.
    goals
        Goal name -> position.
    transport
        The link to the robots.
    shared
        The base's replica of the shared map (already holding the prior).
    metric, planner_params
        For the mission planner.
    vote_scale
        Cost difference (world units) between two arcs' mean costs to the goal that spans the
        whole vote range (:func:`~grammps.paths.votes.arc_votes`' ``scale``); default: each
        robot's longest arc.
    goal_tolerance
        Goal name -> how close to it counts as there (default 1.5 each): how much room a robot
        needs around a goal it is sent to, which idle robots keep clear.
    cost_factory
        Makes the path planners on the shared map, ``cost_factory(grid, goals, robots,
        speeds)`` (a :data:`~grammps.paths.provider.CostProviderFactory`; default:
        :class:`~grammps.paths.provider.GridCostProvider`, one D* Lite per goal).
    hysteresis
        ``(rel, abs)``: a new plan that trades or reorders the visits of the routes being
        driven is adopted only when its cost is lower than keeping them by more than
        ``max(rel * kept cost, abs)`` (see :meth:`replan`); ``(0, 0)``: every plan is
        adopted. Default: :class:`~grammps.sim.scenario.SimParams`' ``hysteresis_rel`` and
        ``hysteresis_abs``.
    """

    #: clearance (metres) an idle robot keeps from another robot's goal or path, beyond bodies
    give_way_margin = 0.5
    #: how far along another robot's path (metres, plus two of its body lengths) an idle robot
    #: keeps clear of it (the farther part still changes as the map is found)
    path_horizon = 12.0

    def __init__(
        self,
        mission: Mission,
        mission_text: str,
        robots: Sequence[str],
        speeds: dict[str, float],
        goals: dict[str, tuple[float, float]],
        start: dict[str, tuple[float, float]],
        transport: Transport,
        shared: SharedMap,
        metric: Metric,
        planner_params: PlannerParams,
        vote_scale: float | None = None,
        goal_tolerance: dict[str, float] | None = None,
        *,
        cost_factory: CostProviderFactory | None = None,
        hysteresis: tuple[float, float] | None = None,
    ) -> None:
        if hysteresis is None:
            d = SimParams.model_validate({})
            hysteresis = (d.hysteresis_rel, d.hysteresis_abs)
        rel, abs_ = hysteresis
        if not (min(rel, abs_) >= 0.0 and math.isfinite(rel + abs_)):
            raise ValueError(f"hysteresis must be two finite numbers >= 0, not {hysteresis}")
        self.hysteresis = (float(rel), float(abs_))
        self.mission = mission
        self.mission_text = mission_text
        self.robots = list(robots)
        self.speeds = speeds
        self.goals = goals
        self.transport = transport
        self.shared = shared
        self.metric = metric
        self.planner_params = planner_params
        self.cost_factory: CostProviderFactory = cost_factory or GridCostProvider
        self.vote_scale = vote_scale
        self.goal_tolerance = {g: (goal_tolerance or {}).get(g, 1.5) for g in goals}
        self.start = dict(start)
        self.positions: dict[str, tuple[float, float]] = dict(start)
        self.poses: dict[str, Pose] = {}
        self.arcs: dict[str, FArr] = {}  # robot -> (arcs, 3): heading, curvature, length
        self.routes: dict[str, list[str]] = {r: [] for r in self.robots}
        self.assigned: dict[str, str | None] = {r: None for r in self.robots}
        self.waiting: dict[str, str] = {}
        #: robot -> the goal it reported standing on, while its assignments keep naming it
        self.holding: dict[str, str] = {}
        #: idle robot -> the point it was sent to, out of the others' way
        self.aside: dict[str, tuple[float, float]] = {}
        #: robot -> the goal it was waiting at and left for another robot that needs it
        self.withheld: dict[str, str] = {}
        self.failed: set[str] = set()
        self.reached: list[dict[str, object]] = []
        self.events: list[dict[str, object]] = []
        self.replans = 0
        #: the amendments taken: time, new mission, the text it replaced, new goal names
        self.amendments: list[dict[str, object]] = []
        self.last_plan: Plan | None = None
        #: the adopted plan's visits (robot -> slots, in step with :attr:`routes` while they
        #: are driven), and what it was planned with (unreachable goals, failed robots, the
        #: visits done); None: no plan adopted by :meth:`replan` (e.g. routes set from outside)
        self._kept: dict[str, list[SlotRef]] | None = None
        self._kept_plan: Plan | None = None
        self._kept_basis: tuple[frozenset[object], frozenset[str], frozenset[SlotRef]] = (
            frozenset(),
            frozenset(),
            frozenset(),
        )
        #: wall seconds per part (see :data:`grammps.sim.loop.TIMED_PARTS`)
        self.timing = {
            "mission planner": 0.0,
            "path planning": 0.0,
            "votes": 0.0,
            "map sharing": 0.0,
        }
        self._pending: list[Changes] = []
        self.map_cells_changed = 0
        self.costs: CostProvider | None = None
        self._grid: GridMap | None = None
        self.planner: MissionPlanner | None = None
        self.complete_time: float | None = None

    # -- life cycle ------------------------------------------------------------------------

    def setup(self) -> None:
        """Subscribe, build the path planners on the shared map, and make the first plan."""
        t0 = _time.perf_counter()
        self.transport.subscribe("map", self._on_map)
        self.transport.subscribe("pose", self._on_pose)
        self.transport.subscribe("arcs", self._on_arcs)
        self.transport.subscribe("status", self._on_status)
        costs = self.cost_provider(
            self.shared, self.goals, self.start, self.speeds, self.cost_factory
        )
        self.costs, self._grid = costs, costs.grid
        self.planner = MissionPlanner(
            self.mission, self.robots, costs, self.metric, self.planner_params
        )
        self.timing["path planning"] += _time.perf_counter() - t0

    def shutdown(self) -> None:
        """Nothing to close."""

    @staticmethod
    def cost_provider(
        shared: SharedMap,
        goals: Mapping[str, Point],
        robots: Mapping[str, Point],
        speeds: Mapping[str, float],
        factory: CostProviderFactory | None = None,
    ) -> CostProvider:
        """The path planners on a shared map, by ``factory`` (default: one D* Lite per goal,
        :class:`~grammps.paths.provider.GridCostProvider`)."""
        return (factory or GridCostProvider)(shared.grid, goals, robots, speeds)

    # -- messages ----------------------------------------------------------------------------

    def _on_map(self, m: Message) -> None:
        t0 = _time.perf_counter()
        if isinstance(m, MapUpdate):
            ch = self.shared.apply(m)
        elif isinstance(m, ClearFootprint):
            ch = self.shared.clear(m)
        else:
            return
        if len(ch):
            self._pending.append(ch)
        self.timing["map sharing"] += _time.perf_counter() - t0

    def _on_pose(self, m: Message) -> None:
        assert isinstance(m, Pose)
        self.poses[m.sender] = m
        self.positions[m.sender] = (m.x, m.y)
        if self.costs is not None:
            self.costs.set_robot_position(m.sender, (m.x, m.y))

    def _on_arcs(self, m: Message) -> None:
        assert isinstance(m, ArcSet)
        self.arcs[m.sender] = np.array(m.arcs, dtype=np.float64).reshape(-1, 3)

    def _on_status(self, m: Message) -> None:
        if isinstance(m, GoalArrival):
            self._arrival(m.robot, m.goal, m.time)
        elif isinstance(m, RobotStatus) and m.state == "failed":
            self._failure(m.robot, m.time)

    # -- inputs from outside the transport (a distributed leader) -----------------------------

    def take_pose(self, m: Pose) -> None:
        """Take in a robot's pose as if it had arrived on ``pose``."""
        self._on_pose(m)

    def take_arcs(self, m: ArcSet) -> None:
        """Take in a robot's arc set as if it had arrived on ``arcs``."""
        self._on_arcs(m)

    def arrival(self, robot: str, goal: str, t: float) -> None:
        """``robot`` reports standing on ``goal`` at ``t`` (as a ``goal_arrival`` would)."""
        self._arrival(robot, goal, t)

    def fail(self, robot: str, t: float, *, replan: bool = True) -> None:
        """``robot`` failed at ``t``: the mission planner drops it; with ``replan``, its goals
        are re-planned at once (as a ``failed`` status would), else at the next plan."""
        if replan:
            self._failure(robot, t)
            return
        assert self.planner is not None
        if robot in self.failed:
            return
        for e in self.planner.robot_failed(robot, t):
            self._emit({**e.to_dict(), "time": t})
        self.failed.add(robot)
        self.waiting.pop(robot, None)
        self.holding.pop(robot, None)
        self.aside.pop(robot, None)
        self.withheld.pop(robot, None)

    def restore(
        self,
        visits: Sequence[tuple[str, str, float]],
        failures: Sequence[tuple[str, float]],
        routes: Mapping[str, Sequence[str]],
        assigned: Mapping[str, str | None],
        holding: Mapping[str, str],
        replans: int,
        amendment: tuple[float, int, str, Mapping[str, Point]] | None = None,
    ) -> None:
        """Resume a mission another base station ran (after :meth:`setup`, before the first
        :meth:`replan`): its completed ``visits`` ``(robot, goal, time)`` and ``failures``
        ``(robot, time)`` are replayed into the mission planner in time order (a visit before a
        failure at the same instant), and its routes, assignments, holdings and replan count
        taken over. Nothing is published.

        ``amendment``: the mission was amended, ``(time, first, text, goals)``: the mission
        ``text`` (with the amendments' new ``goals``) has been in force since ``time``, from
        visit ``first`` on; it is taken after the earlier visits and the failures before
        ``time``.

        Raises
        ------
        InputError
            The amendment does not fit this mission (it cannot, when the state came from a
            base station of the same scenario)."""
        planner = self.planner
        assert planner is not None
        order = [(float(v[2]), 0, i) for i, v in enumerate(visits)]
        order += [(float(f[1]), 1, i) for i, f in enumerate(failures)]
        amended = amendment is None
        for _, kind, i in sorted(order):
            if (
                not amended
                and amendment is not None
                and (
                    (kind == 0 and i >= amendment[1])
                    or (kind == 1 and failures[i][1] >= amendment[0])
                )
            ):
                amended = True
                self._take_amendment(amendment[2], amendment[3], amendment[0], None, "<mission>")
            if kind == 0:
                robot, goal, t = visits[i]
                planner.goal_reached(robot, goal, t)
                self.reached.append({"goal": goal, "robot": robot, "time": t})
            else:
                robot, t = failures[i]
                planner.robot_failed(robot, t)
                self.failed.add(robot)
        if not amended and amendment is not None:
            self._take_amendment(amendment[2], amendment[3], amendment[0], None, "<mission>")
        self.routes = {r: list(routes.get(r, [])) for r in self.robots}
        self.assigned = {r: assigned.get(r) for r in self.robots}
        self.holding = {r: g for r, g in holding.items() if r not in self.failed}
        self.replans = replans
        if planner.finished and self.reached:
            self.complete_time = float(self.reached[-1]["time"])  # type: ignore[arg-type]

    # -- mission planner ---------------------------------------------------------------------

    def amend(
        self,
        mission_text: str,
        goals: Mapping[str, Point],
        t: float,
        tolerance: Mapping[str, float] | None = None,
        *,
        source: str = "<mission>",
    ) -> bool:
        """The operator amends the mission at ``t``: ``mission_text`` replaces what is left,
        with the new ``goals`` (name -> position; ``tolerance``: how close counts as there).

        New goals get path planners on the shared map (the cost provider is rebuilt from the
        factory on the map as it stands, robots where they are now), then the mission planner
        takes the amendment (:meth:`~grammps.planner.MissionPlanner.amend`) and the rest is
        planned at once. Events: ``amended`` (the new text, the remaining text ``before``, the
        new goals and the goals ``dropped``), or ``amendment_refused`` with the message when
        it is bad input (then nothing changes). Returns whether it was taken.
        """
        assert self.planner is not None and self.costs is not None
        self._apply_pending()
        try:
            evs, new = self._take_amendment(mission_text, goals, t, tolerance, source)
        except InputError as exc:
            self._emit(
                {"event": "amendment_refused", "time": t, "mission": mission_text,
                 "error": str(exc)}
            )  # fmt: skip
            return False
        for e in evs:
            ev = {**e.to_dict(), "time": t}
            before = ev.get("before")
            left = set(goals_of(parse_mission(str(before)))) if before else set()
            ev["dropped"] = sorted(left - set(self.planner.plannable.goals))
            self._emit(ev)
        self.amendments.append(
            {"time": t, "mission": mission_text, "before": evs[0].data["before"],
             "goals": sorted(new)}
        )  # fmt: skip
        self.replan(t, "amendment")
        return True

    def _take_amendment(
        self,
        mission_text: str,
        goals: Mapping[str, Point],
        t: float,
        tolerance: Mapping[str, float] | None,
        source: str,
    ) -> tuple[list[Event], dict[str, Point]]:
        """The mission planner takes the amendment (new goals get path planners first);
        its events and the new goals. Nothing is emitted or planned.

        Raises
        ------
        InputError
            The amendment is refused (nothing changed).
        """
        assert self.planner is not None and self.costs is not None
        new = {g: (float(xy[0]), float(xy[1])) for g, xy in goals.items() if g not in self.goals}
        costs = self.costs
        if new:
            costs = self.cost_provider(
                self.shared, {**self.goals, **new}, self.positions, self.speeds,
                self.cost_factory,
            )  # fmt: skip
        evs = self.planner.amend(mission_text, goals, costs if new else None, t, source=source)
        self.goals.update(new)
        self.goal_tolerance.update({g: (tolerance or {}).get(g, 1.5) for g in new})
        self.costs, self._grid = costs, costs.grid
        self._kept, self._kept_plan = None, None  # the visits they held are gone
        self._kept_basis = (frozenset(), frozenset(), frozenset())
        self.waiting.clear()  # a robot waits again if the new mission wants it to
        return list(evs), new

    def _emit(self, ev: dict[str, object]) -> None:
        self.events.append(ev)

    def _arrival(self, robot: str, goal: str, t: float) -> None:
        """``robot`` reports standing on ``goal``: it holds there until sent elsewhere."""
        if robot in self.failed:
            return
        self.holding[robot] = goal
        if self._credit(robot, t):
            self._assign(robot, t)

    def _credit(self, robot: str, t: float) -> bool:
        """Complete every visit ``robot`` can complete where it stands; whether it did any.

        One planner visit per :meth:`~grammps.planner.MissionPlanner.goal_reached`: a robot
        whose next visit is to the goal it stands on completes that one too, at once (a
        repeated visit costs nothing), or waits there for the visits that must come first
        (retried every path planner cycle).
        """
        assert self.planner is not None
        t0 = _time.perf_counter()
        credited = False
        while (goal := self.holding.get(robot)) is not None:
            evs = self.planner.goal_reached(robot, goal, t)
            kinds = {e.kind for e in evs}
            if EventKind.WAITING in kinds:
                if self.waiting.get(robot) != goal:
                    self._emit({**evs[0].to_dict(), "time": t})
                self.waiting[robot] = goal
                break
            self.waiting.pop(robot, None)
            if EventKind.GOAL_REACHED not in kinds:
                break  # nothing of this goal left for this robot
            credited = True
            for e in evs:
                self._emit({**e.to_dict(), "time": t})
            self.reached.append({"goal": goal, "robot": robot, "time": t})
            rt = self.routes.get(robot, [])
            if goal in rt:
                rt.remove(goal)
            if self.planner.finished:
                self.complete_time = t
                break
            if not rt or rt[0] != goal:
                break  # the robot leaves for its next goal
        self.timing["mission planner"] += _time.perf_counter() - t0
        return credited

    def _failure(self, robot: str, t: float) -> None:
        assert self.planner is not None
        if robot in self.failed:
            return
        t0 = _time.perf_counter()
        for e in self.planner.robot_failed(robot, t):
            self._emit({**e.to_dict(), "time": t})
        self.failed.add(robot)
        self.waiting.pop(robot, None)
        self.holding.pop(robot, None)
        self.aside.pop(robot, None)
        self.withheld.pop(robot, None)
        self.timing["mission planner"] += _time.perf_counter() - t0
        self.replan(t, "failure")

    def _assign(self, robot: str, t: float) -> None:
        if robot in self.failed:
            return
        rt = self.routes.get(robot, [])
        goal = rt[0] if rt else None
        if self.withheld.get(robot, goal) != goal:
            del self.withheld[robot]  # the plan changed: no longer kept from that goal
        sent = None if robot in self.withheld else goal
        if self.holding.get(robot, sent) != sent:
            # sent elsewhere: the robot leaves the goal it held (and stops waiting there)
            del self.holding[robot]
            self.waiting.pop(robot, None)
        if sent is not None:
            self.aside.pop(robot, None)
        if goal != self.assigned.get(robot):
            self._emit(
                {"event": "assign", "time": t, "robot": robot, "goal": goal, "route": list(rt)}
            )
        self.assigned[robot] = goal
        spot = self.aside.get(robot)
        self.transport.publish(
            "assign",
            Assignment(
                "base",
                t,
                robot=robot,
                goal=sent,
                route=list(rt),
                aside=None if spot is None else [spot[0], spot[1]],
            ),
        )

    def replan(self, t: float, reason: str = "cycle") -> Plan:
        """Plan the rest of the mission with the current costs; send the assignments.

        The new plan is adopted unless it only trades or reorders the visits of the routes
        being driven and does not beat them by the margin of :attr:`hysteresis`
        (:meth:`_keeping`): then the robots keep their routes (event ``keep``), and the
        ``plan`` event says ``adopted: false``.
        """
        assert self.planner is not None
        self._apply_pending()
        assert self.costs is not None
        t0 = _time.perf_counter()
        # the path planners' searches happen here, not against the mission planner's clock
        self.costs.settle()
        self.timing["path planning"] += _time.perf_counter() - t0
        t0 = _time.perf_counter()
        self.planner.update_costs()
        plan = self.planner.plan()
        self.replans += 1
        self.last_plan = plan
        routes = {
            r: ([] if r in self.failed else list(plan.routes.get(r, []))) for r in self.robots
        }
        slots = {r: ([] if r in self.failed else list(plan.slots.get(r, []))) for r in self.robots}
        kept = self._keeping(routes, slots, plan) if self.replans > 1 else None
        self._emit(
            {
                "event": "plan",
                "time": t,
                "reason": reason,
                "routes": {r: list(rt) for r, rt in routes.items()},
                "cost": plan.cost if plan.cost is not None and math.isfinite(plan.cost) else None,
                "optimal": plan.optimal,
                "plan_seconds": plan.plan_seconds,
                "unreachable": [u.goal for u in plan.unreachable],
                "adopted": kept is None,
            }
        )
        for e in self.planner.unreachable_events(plan):
            self._emit({**e.to_dict(), "time": t})
        if kept is not None:
            cost, new, margin = kept
            self._emit(
                {"event": "keep", "time": t, "cost": cost, "new_cost": new, "margin": margin}
            )
        else:
            if self.replans > 1:
                for change in route_changes(self.routes, routes, self.failed, t):
                    self._emit(change)
            self.routes = routes
            self._kept = slots
            self._kept_plan = plan
            self._kept_basis = (
                frozenset(plan.unreachable),
                frozenset(self.failed),
                frozenset(self.planner.done),
            )
        if self.planner.finished and self.complete_time is None:
            self.complete_time = t
        self.timing["mission planner"] += _time.perf_counter() - t0
        for r in self.robots:
            held = self.holding.get(r)
            if held is not None and r not in self.waiting and self.routes[r][:1] == [held]:
                self._credit(r, t)  # the plan sends a robot to the goal it stands on
            self._assign(r, t)
        return plan

    def _keeping(
        self, routes: dict[str, list[str]], slots: dict[str, list[SlotRef]], plan: Plan
    ) -> tuple[float, float, float] | None:
        """Whether to keep the routes being driven instead of the new plan's ``routes``
        (``slots``, the same by visit): (their cost, the new plan's, the margin), or None to
        adopt the new plan.

        The new plan is adopted when hysteresis is off (``(0, 0)``), when it does not change
        the routes, and whenever the routes being driven are no longer a valid execution of
        the rest of the mission: a robot failed, the unreachable visits changed (one cut off,
        or reachable again), a visit done that they did not hold, routes changed from outside,
        or a leg of them unreachable under the new costs. Otherwise the routes being driven are
        priced by the planner (:meth:`~grammps.planner.MissionPlanner.evaluate`, the timeline
        that priced the new plan, on the current costs), and the new plan is adopted only when
        it is cheaper by more than ``max(rel * kept cost, abs)``. Whichever plan the robots
        drive is the planner's adopted plan (:meth:`~grammps.planner.MissionPlanner.adopt`).
        """
        rel, abs_ = self.hysteresis
        if (rel == 0.0 and abs_ == 0.0) or self._kept is None:
            return None
        assert self.planner is not None and self.costs is not None
        unreachable, failed, done_then = self._kept_basis
        if frozenset(plan.unreachable) != unreachable or frozenset(self.failed) != failed:
            return None
        done = self.planner.done
        held = {s for rt in self._kept.values() for s in rt}
        if any(s not in done_then and s not in held for s in done):
            return None  # a visit done that the routes did not hold: they no longer fit
        plannable = self.planner.plannable
        rest = {r: [s for s in self._kept.get(r, []) if s not in done] for r in self.robots}
        names = {
            r: [plannable.components[c].slots[i].goal for c, i in rt] for r, rt in rest.items()
        }
        if names != {r: list(self.routes.get(r, [])) for r in self.robots} or names == routes:
            return None
        new = plan.cost
        if new is None or self._kept_plan is None:
            return None
        # the planner prices the routes being driven by its own timeline, matched to the very
        # visits they hold; if they stay, it follows them (goal_reached, robot_failed)
        self.planner.adopt(dataclasses.replace(self._kept_plan, routes=names, slots=rest))
        cost = self.planner.evaluate(names)
        margin = 0.0 if cost is None else max(rel * cost, abs_)
        if cost is None or cost - new > margin:
            self.planner.adopt(plan)
            return None
        return cost, new, margin

    def mission_tick(self, t: float) -> None:
        """The mission planner's cycle."""
        if self.planner is not None and not self.planner.finished:
            self.replan(t)

    # -- path planners -----------------------------------------------------------------------

    def _apply_pending(self) -> None:
        if not self._pending or self.costs is None:
            return
        t0 = _time.perf_counter()
        ch = self._pending[0]
        for more in self._pending[1:]:
            ch = ch.merge(more)
        self._pending.clear()
        self.costs.apply(ch)
        self._grid = self.costs.grid
        self.map_cells_changed += len(ch)
        self.timing["path planning"] += _time.perf_counter() - t0

    def path_tick(self, t: float) -> None:
        """The path planners' cycle: repair after map changes, and advise the robots."""
        assert self.costs is not None and self._grid is not None
        self._apply_pending()
        t0 = _time.perf_counter()
        for r in self.robots:
            g = self.assigned.get(r)
            pose = self.poses.get(r)
            if (
                g is None
                or r in self.failed
                or pose is None
                or r not in self.arcs
                or r in self.waiting
                or r in self.withheld
            ):
                continue
            v = self.votes(r, g, (pose.x, pose.y, pose.heading))
            votes = [None if math.isnan(x) else float(x) for x in v.tolist()]
            self.transport.publish(
                f"votes/{r}",
                Votes("base", t, robot=r, goal=g, pose=[pose.x, pose.y, pose.heading], votes=votes),
            )
        self.timing["votes"] += _time.perf_counter() - t0
        for r in list(self.waiting):
            if self._credit(r, t):
                self._assign(r, t)
        t0 = _time.perf_counter()
        self._give_way(t)
        self.timing["path planning"] += _time.perf_counter() - t0

    # -- idle robots keep out of the way -------------------------------------------------------

    def _idle(self, robot: str) -> bool:
        return (
            robot not in self.failed
            and self.assigned.get(robot) is None
            and robot not in self.waiting
            and robot in self.poses
        )

    def _give_way(self, t: float) -> None:
        """Send each idle robot that stands on or next to another robot's goals or path to the
        nearest point out of everyone's way (a robot's body is never terrain: it moves); and
        a robot waiting at a goal that another robot is sent to, until that one is done."""
        idle = [r for r in self.robots if self._idle(r)]
        busy = [r for r in self.robots if r not in self.failed and self.routes.get(r)]
        if not (idle or self.waiting or self.withheld) or not busy:
            return
        paths = self.current_paths()
        for r, g in list(self.withheld.items()):
            gx, gy = self.goals[g]
            if not self._in_way(r, replace(self.poses[r], x=gx, y=gy), {}, heads=True):
                del self.withheld[r]  # nobody needs the room there now: back to the goal
                self.aside.pop(r, None)
                self._assign(r, t)
        for r, g in list(self.waiting.items()):
            if r not in self.poses:
                continue
            blocking = self._in_way(r, self.poses[r], {}, heads=True)
            new = self._aside_spot(r, paths) if blocking else None
            if new is None:
                continue
            self.withheld[r] = g
            self.aside[r] = new
            self._emit(
                {
                    "event": "give_way",
                    "time": t,
                    "robot": r,
                    "to": [round(new[0], 3), round(new[1], 3)],
                    "for": blocking,
                    "leaving": g,
                }
            )
            self._assign(r, t)
        for r in idle:
            pose = self.poses[r]
            spot = self.aside.get(r)
            if spot is not None and math.dist((pose.x, pose.y), spot) > 0.5:
                at_spot = replace(pose, x=spot[0], y=spot[1])
                if not self._in_way(r, at_spot, paths):
                    continue  # on its way to a good spot
            blocking = self._in_way(r, pose, paths)
            if not blocking:
                continue
            new = self._aside_spot(r, paths)
            if new is None or new == spot:
                continue
            self.aside[r] = new
            self._emit(
                {
                    "event": "give_way",
                    "time": t,
                    "robot": r,
                    "to": [round(new[0], 3), round(new[1], 3)],
                    "for": blocking,
                }
            )
            self._assign(r, t)

    def _keep_clear(
        self, robot: str, paths: dict[str, list[tuple[float, float]]], heads: bool = False
    ) -> list[tuple[str, FArr, FArr]]:
        """What ``robot`` must keep clear of: per other robot with a route, points and the
        room each needs (its goals, or only its next one with ``heads``: its body standing
        on them; its path: its half-width), plus :attr:`give_way_margin`."""
        out: list[tuple[str, FArr, FArr]] = []
        for o in self.robots:
            if o == robot or o in self.failed or not self.routes.get(o):
                continue
            po = self.poses.get(o)
            rad = po.radius if po is not None else 0.0
            half_w = po.width / 2 if po is not None else 0.0
            goals = list(dict.fromkeys(self.routes[o][: 1 if heads else None]))
            path = self._path_ahead(paths.get(o, []), self.path_horizon + 4.0 * rad)
            pts = [self.goals[g] for g in goals] + path
            need = [rad] * len(goals) + [half_w] * len(path)
            out.append(
                (
                    o,
                    np.array(pts, dtype=np.float64).reshape(-1, 2),
                    np.array(need) + self.give_way_margin,
                )
            )
        return out

    @staticmethod
    def _path_ahead(path: list[tuple[float, float]], length: float) -> list[tuple[float, float]]:
        """The first ``length`` metres of a path (its points)."""
        out: list[tuple[float, float]] = []
        for i, p in enumerate(path):
            if i and length <= 0:
                break
            if i:
                length -= math.dist(path[i - 1], p)
            out.append(p)
        return out

    def _in_way(
        self,
        robot: str,
        pose: Pose,
        paths: dict[str, list[tuple[float, float]]],
        heads: bool = False,
    ) -> list[str]:
        """The robots whose goals (``heads``: next goal) or path the body of ``robot`` at
        ``pose`` is in the way of."""
        c, s = math.cos(pose.heading), math.sin(pose.heading)
        hl, hw = pose.length / 2, pose.width / 2
        out = []
        for o, pts, need in self._keep_clear(robot, paths, heads):
            if not pts.shape[0]:
                continue
            dx, dy = pts[:, 0] - pose.x, pts[:, 1] - pose.y
            lx = np.maximum(np.abs(c * dx + s * dy) - hl, 0.0)
            ly = np.maximum(np.abs(-s * dx + c * dy) - hw, 0.0)
            if bool((np.hypot(lx, ly) < need).any()):
                out.append(o)
        return out

    def _aside_spot(
        self, robot: str, paths: dict[str, list[tuple[float, float]]]
    ) -> tuple[float, float] | None:
        """The nearest cell centre of the planning map, reachable in a straight line over
        traversable cells, where the robot's body (any heading) is clear of everyone's goals,
        paths and bodies (None: nowhere near)."""
        assert self._grid is not None
        grid = self._grid
        res = grid.resolution
        pose = self.poses[robot]
        here = (pose.x, pose.y)
        reach = 4.0 * pose.radius + 8.0
        r0, c0 = grid.world_to_cell(here) if grid.contains(here) else (0, 0)
        k = math.ceil(reach / res)
        rows, cols = grid.shape
        rs = np.arange(max(0, r0 - k), min(rows, r0 + k + 1))
        cs = np.arange(max(0, c0 - k), min(cols, c0 + k + 1))
        rr, cc = (a.ravel() for a in np.meshgrid(rs, cs, indexing="ij"))
        ox, oy = grid.origin
        px = ox + (cc + 0.5) * res
        py = oy + (rr + 0.5) * res
        d_here = np.hypot(px - here[0], py - here[1])
        ok = np.isfinite(grid.costs[rr, cc]) & (d_here <= reach)
        # clear by a little more than needed, so that a path's small shifts leave it clear
        extra = pose.radius + 0.5 * res
        for _, pts, need in self._keep_clear(robot, paths):
            for (gx, gy), n in zip(pts.tolist(), need.tolist(), strict=True):
                ok &= np.hypot(px - gx, py - gy) >= n + extra
        for o, po in self.poses.items():
            if o != robot:
                ok &= np.hypot(px - po.x, py - po.y) >= po.radius + extra + self.give_way_margin
        order = d_here
        if pose.length > pose.width:
            # a car: a spot ahead is nearer to drive to than one behind, and both than one
            # beside it (which takes a loop as wide as two turning circles)
            c, s = math.cos(pose.heading), math.sin(pose.heading)
            ahead = c * (px - here[0]) + s * (py - here[1])
            side = np.abs(-s * (px - here[0]) + c * (py - here[1]))
            cone = side <= 0.7 * np.abs(ahead)
            order = np.where(
                cone & (ahead > 0), d_here, np.where(cone, 2.0 * d_here + 10.0, 3.0 * d_here + 20.0)
            )
        for i in np.flatnonzero(ok)[np.argsort(order[ok], kind="stable")].tolist():
            spot = (float(px[i]), float(py[i]))
            if self._straight_free(here, spot, pose.radius):
                return spot
        return None

    def _straight_free(self, a: tuple[float, float], b: tuple[float, float], radius: float) -> bool:
        """Whether the segment ``a``-``b`` and a disc of ``radius`` at ``b`` cross only
        traversable cells of the planning map."""
        assert self._grid is not None
        grid = self._grid
        res = grid.resolution
        n = max(2, math.ceil(math.dist(a, b) / (0.5 * res)) + 1)
        s = np.linspace(0.0, 1.0, n)
        pts = np.stack([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])], axis=1)
        ang = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        for rad in (0.5 * radius, radius):
            ring = np.stack([b[0] + rad * np.cos(ang), b[1] + rad * np.sin(ang)], axis=1)
            pts = np.concatenate([pts, ring])
        ox, oy = grid.origin
        cols = np.floor((pts[:, 0] - ox) / res).astype(np.int64)
        rows = np.floor((pts[:, 1] - oy) / res).astype(np.int64)
        nr, nc = grid.shape
        inside = (rows >= 0) & (rows < nr) & (cols >= 0) & (cols < nc)
        if not inside.all():
            return False
        # the robot's own cell may be grown around (it escapes from there): skip the start
        start = np.hypot(pts[:, 0] - a[0], pts[:, 1] - a[1]) < res
        return bool(np.isfinite(grid.costs[rows[~start], cols[~start]]).all())

    def votes(self, robot: str, goal: str, pose: tuple[float, float, float]) -> FArr:
        """The votes of ``goal``'s planner on the arcs of ``robot`` at ``pose`` (NaN: vetoed)."""
        assert self.costs is not None and self._grid is not None
        arcs = self.arcs[robot]
        if arcs.shape[0] == 0:
            return np.zeros(0)
        scale = self.vote_scale if self.vote_scale is not None else float(arcs[:, 2].max())
        planner: PathPlanner = self.costs.planner(goal)
        reach = float(arcs[:, 2].max()) + 1.0
        standing = [
            (p.x, p.y, p.heading, p.length / 2, p.width / 2)
            for o, p in self.poses.items()
            if o != robot
            and not p.moving
            and math.hypot(p.x - pose[0], p.y - pose[1]) < reach + p.radius
        ]
        if standing:
            me = self.poses.get(robot)
            planner = _AroundBodies.make(
                planner,
                self._grid,
                (pose[0], pose[1]),
                reach,
                standing,
                me.width / 2 if me else 0.0,
                (self.goals[goal], self.goal_tolerance[goal]),
            )
        return arc_votes(
            planner,
            (pose[0], pose[1]),
            pose[2] + arcs[:, 0],
            arcs[:, 1],
            arcs[:, 2],
            self._grid,
            scale=scale,
        )

    @property
    def adopted_plan(self) -> Plan | None:
        """The plan whose routes the robots drive (:attr:`last_plan` may be one not adopted;
        None before the first, and right after an amendment)."""
        return self._kept_plan

    def current_paths(self) -> dict[str, list[tuple[float, float]]]:
        """Each working robot's current path to its next goal (world points)."""
        out: dict[str, list[tuple[float, float]]] = {}
        if self.costs is None or self._grid is None:
            return out
        grid = self._grid
        for r in self.robots:
            g = self.assigned.get(r)
            if g is None or r in self.failed or r not in self.positions:
                continue
            cells = self.costs.robot_path(r, g)
            if not cells:
                out[r] = []
                continue
            pts = [grid.cell_to_world(c) for c in cells[1:]]
            out[r] = [self.positions[r], *pts[:-1], self.goals[g]]
        return out


_MOVES = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]


class _AroundBodies:
    """A goal's planner with the robots that stand still near a robot planned around.

    The costs to the goal inside a window around the robot are searched again (Dijkstra, the
    grid's moves) with the standing bodies (grown by the robot's half-width) as obstacles,
    from the window's edge and from the free cells within the goal's tolerance, where they are
    the planner's own. So the votes lead around a robot that stands in the way instead of into
    it, and to a free part of the goal's tolerance when a robot stands on the goal itself; the
    bodies never enter the map or the mission planner's costs. Outside the window the costs
    are the planner's.
    """

    def __init__(self, planner: PathPlanner, field: FArr, r0: int, c0: int) -> None:
        self._planner = planner
        self._field = field
        self._r0, self._c0 = r0, c0

    @classmethod
    def make(
        cls,
        planner: PathPlanner,
        grid: GridMap,
        at: tuple[float, float],
        reach: float,
        bodies: list[tuple[float, float, float, float, float]],
        grow: float,
        goal: tuple[tuple[float, float], float],
    ) -> PathPlanner:
        """The planner seen around ``bodies`` within ``reach`` of ``at`` (or ``planner``);
        ``goal`` is the goal's position and tolerance."""
        res = grid.resolution
        rows, cols = grid.shape
        rc, cc = grid.world_to_cell(at) if grid.contains(at) else (-1, -1)
        if rc < 0:
            return planner
        k = math.ceil(reach / res) + 1
        r0, r1 = max(0, rc - k), min(rows, rc + k + 1)
        c0, c1 = max(0, cc - k), min(cols, cc + k + 1)
        costs = grid.costs[r0:r1, c0:c1]
        blocked = np.zeros(costs.shape, dtype=bool)
        origin = (grid.origin[0] + c0 * res, grid.origin[1] + r0 * res)
        for body in bodies:
            cells = body_cells(costs.shape, origin, res, body, grow)
            if cells is not None:
                rs, cs, inside = cells
                blocked[rs, cs] |= inside
        if not blocked.any():
            return planner
        free = np.isfinite(costs) & ~blocked
        h, w = costs.shape
        field = np.full((h, w), math.inf)
        source = np.zeros((h, w), dtype=bool)
        source[0, :] = source[-1, :] = source[:, 0] = source[:, -1] = True
        (gx, gy), tol = goal
        yy = origin[1] + (np.arange(h) + 0.5) * res
        xx = origin[0] + (np.arange(w) + 0.5) * res
        source |= np.hypot(xx[None, :] - gx, yy[:, None] - gy) <= tol
        gr, gc = planner.goal
        if r0 <= gr < r1 and c0 <= gc < c1:
            source[gr - r0, gc - c0] = True
        source &= free
        er, ec = np.nonzero(source)
        if er.shape[0]:
            field[er, ec] = planner.costs_to_goal(np.stack([er + r0, ec + c0], axis=1))
        heap = [
            (float(field[r, c]), r, c) for r, c in zip(*np.nonzero(np.isfinite(field)), strict=True)
        ]
        heapq.heapify(heap)
        while heap:
            d, r, c = heapq.heappop(heap)
            if d > field[r, c]:
                continue
            for dr, dc in _MOVES:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w) or not free[nr, nc]:
                    continue
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                step = math.sqrt(2.0) if dr and dc else 1.0
                nd = d + step * res * 0.5 * (costs[r, c] + costs[nr, nc])
                if nd < field[nr, nc]:
                    field[nr, nc] = nd
                    heapq.heappush(heap, (nd, nr, nc))
        return cls(planner, field, r0, c0)

    @property
    def goal(self) -> Cell:
        """The goal cell."""
        return self._planner.goal

    def cost_to_goal(self, cell: Cell) -> float:
        """The cost from ``cell`` to the goal, around the bodies."""
        return float(self.costs_to_goal(np.array([cell]))[0])

    def costs_to_goal(self, cells: npt.ArrayLike) -> FArr:
        """:meth:`cost_to_goal` of an ``(k, 2)`` array of cells."""
        cs = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        h, w = self._field.shape
        lr, lc = cs[:, 0] - self._r0, cs[:, 1] - self._c0
        inside = (lr >= 0) & (lr < h) & (lc >= 0) & (lc < w)
        out = np.empty(cs.shape[0])
        out[inside] = self._field[lr[inside], lc[inside]]
        if (~inside).any():
            out[~inside] = self._planner.costs_to_goal(cs[~inside])
        return out

    def path_from(self, cell: Cell, max_cells: int | None = None) -> list[Cell]:
        """The planner's path (bodies are not planned around beyond the votes)."""
        return self._planner.path_from(cell, max_cells)

    def update(self, changes: Changes) -> None:
        """Read only: change the map through the cost provider."""
        raise TypeError("a view around bodies is read only")

    def move_goal(self, goal: Cell) -> None:
        """Read only: move goals through the cost provider."""
        raise TypeError("a view around bodies is read only")

    def set_focus(self, cells: npt.ArrayLike, radius: float | npt.ArrayLike = 0.0) -> None:
        """Nothing to focus: the window is searched whole."""
