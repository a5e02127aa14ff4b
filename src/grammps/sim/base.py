"""The base station: the mission planner and the path planners, on their own clocks.

The base hears everything the robots send (map updates, poses, arc sets, arrivals, failures)
over the transport and answers with assignments (mission planner) and votes (path planners).

* Path planner cycle (:meth:`BaseStation.path_tick`): apply the cost change lists that came in,
  vote on each driving robot's arcs for the goal it is sent to, retry visits that had to wait.
  The path planners are a :class:`grammps.paths.provider.GridCostProvider` (one D* Lite per
  goal): it gives the mission planner its costs, and its planners give the votes
  (:func:`grammps.paths.votes.arc_votes`).
* Mission planner cycle (:meth:`BaseStation.mission_tick`): replan with the current costs from
  where the robots are. Reached goals were pruned when reached; a failure replans at once.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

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
from grammps.mission.ast import Mission
from grammps.mission.metric import Metric
from grammps.paths.grid import Changes, GridMap
from grammps.paths.provider import GridCostProvider
from grammps.paths.votes import arc_votes
from grammps.planner import EventKind, MissionPlanner, Plan, PlannerParams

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
    """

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
    ) -> None:
        self.mission = mission
        self.mission_text = mission_text
        self.robots = list(robots)
        self.speeds = speeds
        self.goals = goals
        self.transport = transport
        self.shared = shared
        self.metric = metric
        self.planner_params = planner_params
        self.vote_scale = vote_scale
        self.start = dict(start)
        self.positions: dict[str, tuple[float, float]] = dict(start)
        self.poses: dict[str, Pose] = {}
        self.arcs: dict[str, FArr] = {}  # robot -> (arcs, 3): heading, curvature, length
        self.routes: dict[str, list[str]] = {r: [] for r in self.robots}
        self.assigned: dict[str, str | None] = {r: None for r in self.robots}
        self.waiting: dict[str, str] = {}
        self.failed: set[str] = set()
        self.reached: list[dict[str, object]] = []
        self.events: list[dict[str, object]] = []
        self.replans = 0
        self.last_plan: Plan | None = None
        self.timing = {"mission planner": 0.0, "path planners": 0.0}
        self._pending: list[Changes] = []
        self.map_cells_changed = 0
        self.costs: GridCostProvider | None = None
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
        grid = self.shared.grid
        costs = GridCostProvider(grid, self.goals, self.start, self.speeds)
        self.costs, self._grid = costs, grid
        self.planner = MissionPlanner(
            self.mission, self.robots, costs, self.metric, self.planner_params
        )
        self.timing["path planners"] += _time.perf_counter() - t0

    def shutdown(self) -> None:
        """Nothing to close."""

    # -- messages ----------------------------------------------------------------------------

    def _on_map(self, m: Message) -> None:
        if isinstance(m, MapUpdate):
            ch = self.shared.apply(m)
        elif isinstance(m, ClearFootprint):
            ch = self.shared.clear(m)
        else:
            return
        if len(ch):
            self._pending.append(ch)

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

    # -- mission planner ---------------------------------------------------------------------

    def _emit(self, ev: dict[str, object]) -> None:
        self.events.append(ev)

    def _arrival(self, robot: str, goal: str, t: float) -> None:
        assert self.planner is not None
        t0 = _time.perf_counter()
        evs = self.planner.goal_reached(robot, goal, t)
        kinds = {e.kind for e in evs}
        if EventKind.WAITING in kinds:
            if self.waiting.get(robot) != goal:
                self._emit({**evs[0].to_dict(), "time": t})
            self.waiting[robot] = goal
        elif EventKind.GOAL_REACHED in kinds:
            self.waiting.pop(robot, None)
            for e in evs:
                self._emit({**e.to_dict(), "time": t})
            self.reached.append({"goal": goal, "robot": robot, "time": t})
            rt = self.routes.get(robot, [])
            if goal in rt:
                rt.remove(goal)
            if self.planner.finished:
                self.complete_time = t
            self._assign(robot, t)
        self.timing["mission planner"] += _time.perf_counter() - t0

    def _failure(self, robot: str, t: float) -> None:
        assert self.planner is not None
        if robot in self.failed:
            return
        t0 = _time.perf_counter()
        for e in self.planner.robot_failed(robot, t):
            self._emit({**e.to_dict(), "time": t})
        self.failed.add(robot)
        self.waiting.pop(robot, None)
        self.timing["mission planner"] += _time.perf_counter() - t0
        self.replan(t, "failure")

    def _assign(self, robot: str, t: float) -> None:
        if robot in self.failed:
            return
        rt = self.routes.get(robot, [])
        goal = rt[0] if rt else None
        if goal != self.assigned.get(robot):
            self._emit(
                {"event": "assign", "time": t, "robot": robot, "goal": goal, "route": list(rt)}
            )
        self.assigned[robot] = goal
        self.transport.publish(
            "assign", Assignment("base", t, robot=robot, goal=goal, route=list(rt))
        )

    def replan(self, t: float, reason: str = "cycle") -> Plan:
        """Plan the rest of the mission with the current costs; send the assignments."""
        assert self.planner is not None
        self._apply_pending()
        assert self.costs is not None
        t0 = _time.perf_counter()
        # the path planners' searches happen here, not against the mission planner's clock
        self.costs.settle()
        self.timing["path planners"] += _time.perf_counter() - t0
        t0 = _time.perf_counter()
        self.planner.update_costs()
        plan = self.planner.plan()
        self.replans += 1
        self.last_plan = plan
        routes = {
            r: ([] if r in self.failed else list(plan.routes.get(r, []))) for r in self.robots
        }
        self._emit(
            {
                "event": "plan",
                "time": t,
                "reason": reason,
                "routes": routes,
                "cost": plan.cost if plan.cost is not None and math.isfinite(plan.cost) else None,
                "optimal": plan.optimal,
                "plan_seconds": plan.plan_seconds,
                "unreachable": [u.goal for u in plan.unreachable],
            }
        )
        for e in self.planner.unreachable_events(plan):
            self._emit({**e.to_dict(), "time": t})
        if self.replans > 1:
            for change in route_changes(self.routes, routes, self.failed, t):
                self._emit(change)
        self.routes = routes
        if self.planner.finished and self.complete_time is None:
            self.complete_time = t
        self.timing["mission planner"] += _time.perf_counter() - t0
        for r in self.robots:
            self._assign(r, t)
        return plan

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
        self.timing["path planners"] += _time.perf_counter() - t0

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
            ):
                continue
            v = self.votes(r, g, (pose.x, pose.y, pose.heading))
            votes = [None if math.isnan(x) else float(x) for x in v.tolist()]
            self.transport.publish(
                f"votes/{r}",
                Votes("base", t, robot=r, goal=g, pose=[pose.x, pose.y, pose.heading], votes=votes),
            )
        self.timing["path planners"] += _time.perf_counter() - t0
        for r, g in list(self.waiting.items()):
            self._arrival(r, g, t)

    def votes(self, robot: str, goal: str, pose: tuple[float, float, float]) -> FArr:
        """The votes of ``goal``'s planner on the arcs of ``robot`` at ``pose`` (NaN: vetoed)."""
        assert self.costs is not None and self._grid is not None
        arcs = self.arcs[robot]
        if arcs.shape[0] == 0:
            return np.zeros(0)
        scale = self.vote_scale if self.vote_scale is not None else float(arcs[:, 2].max())
        return arc_votes(
            self.costs.planner(goal),
            (pose[0], pose[1]),
            pose[2] + arcs[:, 0],
            arcs[:, 1],
            arcs[:, 2],
            self._grid,
            scale=scale,
        )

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
