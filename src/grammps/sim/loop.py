"""The simulation: the true world, the robots and the base, each on its own simulated clock.

The loop advances simulated time by the navigators' period ``dt``. At each step every robot
perceives and navigates; the path planners run when their period has passed, the mission
planner when its (longer) period has; the transport delivers between the parts. None waits for
another: a navigator drives on the latest votes it has, a path planner plans on the map it has.

Recording and drawing hang on :class:`SimObserver` callbacks; the core prints nothing.

Example
-------
One omni robot sent across an empty 12 x 8 m world (a shipped scenario loads the same way:
``SimScenario.load(shipped_scenarios()["one-car"])``):

>>> from grammps.sim.scenario import SimScenario
>>> sc = SimScenario.from_data(
...     {
...         "world": {"size": [12, 8]},
...         "robots": [{"name": "R1", "position": [2, 4], "kind": "omni", "speed": 1.5}],
...         "goals": [{"name": "G1", "position": [10, 4]}],
...         "mission": "R1(G1)",
...     },
...     source="example",
... )
>>> result = Simulation(sc, record_frames=False).run()
>>> result.summary["completed"], [g["goal"] for g in result.summary["goals_reached"]]
(True, ['G1'])
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from functools import partial
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from grammps.errors import InputError
from grammps.intercom.mapping import SharedMap, obstacle_map
from grammps.intercom.transport import Transport
from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.paths.planner import PathPlannerFactory
from grammps.paths.processing import reduce_resolution
from grammps.paths.provider import CostProvider, CostProviderFactory, GridCostProvider
from grammps.planner import PlannerParams
from grammps.scenario import AmendmentSpec
from grammps.sim import _kernels as K
from grammps.sim import parts
from grammps.sim.base import BaseStation
from grammps.sim.parts import NavigatorFactory, TransportFactory, VehicleFactory
from grammps.sim.result import Frame, RobotRecord, RunResult, RunSummary, WorldRecord
from grammps.sim.robot import Robot, RobotState, Sensor
from grammps.sim.scenario import FailEvent, ObstacleEvent, SimRobotSpec, SimScenario
from grammps.sim.vehicle import Vehicle
from grammps.sim.world import World, build_prior, build_world

__all__ = [
    "TIMED_PARTS",
    "NullObserver",
    "SimObserver",
    "SimStatus",
    "Simulation",
    "StartMap",
    "body_in_obstacle",
    "goal_positions",
    "grid_costs",
    "rects_gap",
    "robot_speeds",
    "start_costs",
    "start_map",
    "start_positions",
]

FArr = npt.NDArray[np.float64]

#: the parts a run's wall time is split into (:attr:`RunResult.timing`, setup included; each
#: part's own work, wherever it happens): perception (ray casting), map sharing (map updates
#: made, heard and merged into the shared map), path planning (applying map changes to the
#: path planners, settling every cost before a plan, paths for giving way), votes (the vote
#: vectors, with the path planners' repairs they trigger), mission planner, navigator (stop-and-
#: wait, the navigators' cycles), vehicle (motion), other (the rest: transport, safety checks,
#: recording). ``timing["setup"]`` is the setup's wall time (its work is in the parts too).
TIMED_PARTS = (
    "perception",
    "map sharing",
    "path planning",
    "votes",
    "mission planner",
    "navigator",
    "vehicle",
    "other",
)


class SimStatus(StrEnum):
    """The simulation's status (py_trees style)."""

    INVALID = "invalid"  # not set up
    RUNNING = "running"
    SUCCESS = "success"  # the mission was completed
    FAILURE = "failure"  # it could not be completed (or time ran out)


class SimObserver(Protocol):
    """Callbacks of a run (all optional in :class:`NullObserver`)."""

    def on_start(self, sim: Simulation) -> None:
        """The simulation is set up."""
        ...

    def on_event(self, event: dict[str, Any]) -> None:
        """An event was logged."""
        ...

    def on_step(self, sim: Simulation) -> None:
        """A step was simulated."""
        ...

    def on_end(self, result: RunResult) -> None:
        """The run is over."""
        ...


class NullObserver:
    """An observer that does nothing (subclass it and override what you need)."""

    def on_start(self, sim: Simulation) -> None:
        """Nothing."""

    def on_event(self, event: dict[str, Any]) -> None:
        """Nothing."""

    def on_step(self, sim: Simulation) -> None:
        """Nothing."""

    def on_end(self, result: RunResult) -> None:
        """Nothing."""


def body_in_obstacle(world: World, truth: npt.NDArray[np.uint8], vehicle: Vehicle) -> bool:
    """Whether ``vehicle``'s body overlaps an obstacle of the true world (``truth``: the
    world's occupancy as ``uint8``), by half a raster cell less than the body on each side."""
    w, v = world, vehicle
    return bool(
        K.footprint_blocked(
            truth,
            1,
            w.origin[0],
            w.origin[1],
            0.0 + w.resolution,
            v.x,
            v.y,
            v.heading,
            v.params.half_length - 0.5 * w.resolution,
            v.params.half_width - 0.5 * w.resolution,
        )
    )


def _corners(x: float, y: float, h: float, hl: float, hw: float) -> FArr:
    c, s = math.cos(h), math.sin(h)
    loc = np.array([(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)])
    return np.stack([x + c * loc[:, 0] - s * loc[:, 1], y + s * loc[:, 0] + c * loc[:, 1]], axis=1)


def rects_gap(
    a: tuple[float, float, float, float, float], b: tuple[float, float, float, float, float]
) -> float:
    """A lower bound of the gap between two rectangles ``(x, y, heading, hl, hw)``.

    The largest separation along the four edge normals (0 when they overlap): exact when the
    closest features are an edge and a vertex, which is what matters for a safety check.

    >>> rects_gap((0, 0, 0, 1, 1), (3, 0, 0, 1, 1))
    1.0
    """
    pa, pb = _corners(*a), _corners(*b)
    best = 0.0
    for h in (a[2], b[2]):
        for axis in ((math.cos(h), math.sin(h)), (-math.sin(h), math.cos(h))):
            ax = np.array(axis)
            ra, rb = pa @ ax, pb @ ax
            sep = max(float(rb.min() - ra.max()), float(ra.min() - rb.max()))
            best = max(best, sep)
    return best


@dataclass(frozen=True)
class StartMap:
    """What the robots know of the world at the start, and the truth it was taken from.

    Parameters
    ----------
    world
        The true world.
    prior_fine
        The obstacle cells known at the start, on the world's raster.
    prior_coarse
        The same on the shared map's cells (a cell is an obstacle when any fine cell is).
    factor
        World raster cells per shared-map cell along each side.
    shared
        A shared map holding the prior (the base's replica at the start).
    """

    world: World
    prior_fine: npt.NDArray[np.bool_]
    prior_coarse: npt.NDArray[np.bool_]
    factor: int
    shared: SharedMap


def start_map(scenario: SimScenario) -> StartMap:
    """Build the true world and what the robots know of it at the start (the prior).

    Raises :class:`~grammps.errors.InputError` when a robot or a goal is inside an obstacle.
    """
    sc, p = scenario, scenario.sim
    world = build_world(sc)
    prior_fine = build_prior(sc, world)
    f = round(p.map_resolution / world.resolution)
    rows, cols = world.shape
    shared = SharedMap(
        (-(-rows // f), -(-cols // f)),
        world.origin,
        p.map_resolution,
        sc.robot_names,
        grow=max(s.body[0] for s in sc.robots) / 2,
        caution=p.caution,
        caution_cost=p.caution_cost,
    )
    fine = obstacle_map(prior_fine, world.origin, world.resolution)
    prior_coarse = np.isinf(reduce_resolution(fine, f).costs)
    shared.set_prior(prior_coarse)
    return StartMap(world, prior_fine, prior_coarse, f, shared)


def goal_positions(scenario: SimScenario) -> dict[str, tuple[float, float]]:
    """Goal name -> position."""
    return {g.name: (float(g.position[0]), float(g.position[1])) for g in scenario.goals}


def start_positions(scenario: SimScenario) -> dict[str, tuple[float, float]]:
    """Robot name -> start position."""
    return {r.name: (float(r.position[0]), float(r.position[1])) for r in scenario.robots}


def robot_speeds(scenario: SimScenario) -> dict[str, float]:
    """Robot name -> speed."""
    return {r.name: float(r.speed) for r in scenario.robots}


def grid_costs(path_planner: PathPlannerFactory) -> CostProviderFactory:
    """The cost provider factory of a :class:`~grammps.paths.provider.GridCostProvider` whose
    goals' planners ``path_planner`` makes."""
    return partial(GridCostProvider, planner_factory=path_planner)


def start_costs(
    scenario: SimScenario, cost_factory: CostProviderFactory | None = None
) -> CostProvider:
    """The path planners' costs over what the robots know at the start: the costs of the
    first plan of a run (:meth:`BaseStation.cost_provider` on :func:`start_map`'s shared map),
    for planning a simulation scenario without simulating it. ``cost_factory`` makes them
    (default: a grid cost provider with the path planner the scenario's ``parts`` names).

    Raises :class:`~grammps.errors.InputError` for a robot or goal inside an obstacle or off
    the map.
    """
    shared = start_map(scenario).shared
    factory = cost_factory or grid_costs(parts.path_planner_factory(scenario.parts))
    return BaseStation.cost_provider(
        shared,
        goal_positions(scenario),
        start_positions(scenario),
        robot_speeds(scenario),
        factory,
    )


class Simulation:
    """A whole mission in simulation (a Behaviour: ``setup``, ``tick``, ``shutdown``).

    Every replaceable part (``grammps.sim.parts``) is the built-in one the scenario's
    ``parts`` names unless a factory is given here.

    Parameters
    ----------
    scenario
        The scenario.
    navigator_factory
        Makes each robot's navigator, ``navigator_factory(robot_spec)`` (any
        :class:`~grammps.sim.navigator.LocalNavigator`).
    vehicle_factory
        Makes each robot's vehicle at its start pose, ``vehicle_factory(robot_spec)`` (any
        :class:`~grammps.sim.vehicle.Vehicle`; default: by the robot's ``kind``).
    transport
        The transport (any :class:`~grammps.intercom.transport.Transport`), or
    transport_factory
        what makes it, ``transport_factory()`` (give at most one of the two).
    path_planner_factory
        Makes each goal's path planner, ``path_planner_factory(grid, goal_cell)`` (any
        :class:`~grammps.paths.planner.PathPlanner`), for the default cost provider; or
    cost_provider_factory
        makes the base station's cost provider, ``cost_provider_factory(grid, goals, robots,
        speeds)`` (any :class:`~grammps.paths.provider.CostProvider`; give at most one of the
        two).
    observers
        Callbacks.
    record_frames
        Keep snapshots for an animation (every ``scenario.sim.frame_period`` seconds).
    """

    def __init__(
        self,
        scenario: SimScenario,
        *,
        navigator_factory: NavigatorFactory | None = None,
        vehicle_factory: VehicleFactory | None = None,
        transport: Transport | None = None,
        transport_factory: TransportFactory | None = None,
        path_planner_factory: PathPlannerFactory | None = None,
        cost_provider_factory: CostProviderFactory | None = None,
        observers: Sequence[SimObserver] = (),
        record_frames: bool = True,
    ) -> None:
        if transport is not None and transport_factory is not None:
            raise ValueError("give a transport or a transport_factory, not both")
        if path_planner_factory is not None and cost_provider_factory is not None:
            raise ValueError("give a path_planner_factory or a cost_provider_factory, not both")
        self.scenario = scenario
        self.params = scenario.sim
        chosen = scenario.parts
        self.navigator_factory: NavigatorFactory = navigator_factory or parts.navigator_factory(
            chosen
        )
        self.vehicle_factory: VehicleFactory = vehicle_factory or parts.default_vehicle
        self.cost_factory: CostProviderFactory = cost_provider_factory or grid_costs(
            path_planner_factory or parts.path_planner_factory(chosen)
        )
        self.transport: Transport = (
            transport
            if transport is not None
            else (transport_factory or parts.transport_factory(chosen))()
        )
        self.observers = list(observers)
        self.record_frames = record_frames
        self.status = SimStatus.INVALID
        self.time = 0.0
        self.steps = 0
        self.events: list[dict[str, Any]] = []
        self.robots: list[Robot] = []
        self.frames: list[Frame] = []
        self.collisions = 0
        self.close_calls = 0
        self.min_gap = math.inf
        self.timing: dict[str, float] = {}
        self._tracks: dict[str, list[tuple[float, float, float, float]]] = {}
        self._t_wall0 = 0.0

    # -- setup -------------------------------------------------------------------------------

    def setup(self) -> None:
        """Build the world, the robots and the base; connect them; make the first plan."""
        t0 = _time.perf_counter()
        self._t_wall0 = t0
        known = self._build_world()
        specs = self._priority_order()
        self._build_robots(specs, known)
        self._schedule_events()
        self.base = self._build_base(specs, known.shared)
        self._connect()
        self._start_clocks(setup_seconds=_time.perf_counter() - t0)
        self._collect_events()
        self._frame()
        for o in self.observers:
            o.on_start(self)

    # the parts of setup, one responsibility each

    def _build_world(self) -> StartMap:
        """The true world, its raster, and what the robots know of it at the start."""
        sc, p = self.scenario, self.params
        known = start_map(sc)
        self.world: World = known.world
        self.truth = self.world.occupancy.astype(np.uint8)
        self.factor = known.factor
        self.prior_coarse = known.prior_coarse
        self.goals = goal_positions(sc)
        self.goal_tolerance = {g.name: g.tolerance or p.goal_tolerance for g in sc.goals}
        return known

    def _priority_order(self) -> list[SimRobotSpec]:
        """The robots by stop-and-wait priority (``priority``, else file order)."""
        robots = self.scenario.robots
        order = sorted(
            range(len(robots)),
            key=lambda i: (robots[i].priority if robots[i].priority is not None else i, i),
        )
        specs = [robots[i] for i in order]
        self.robot_specs = {s.name: s for s in specs}
        return specs

    def _build_robots(self, specs: list[SimRobotSpec], known: StartMap) -> None:
        """Each robot with its vehicle and navigator (from the factories), in priority order."""
        p = self.params
        stop_distance = p.stop_distance or (
            max(s.sensor_range for s in specs) + max(s.body[1] for s in specs)
        )
        for prio, spec in enumerate(specs):
            veh = self.vehicle_factory(spec)
            robot = Robot(
                spec.name,
                prio,
                veh,
                Sensor(spec.sensor_range, math.radians(spec.sensor_fov)),
                self.navigator_factory(spec),
                self.transport,
                known.prior_fine,
                self.world.origin,
                self.world.resolution,
                self.factor,
                stop_distance,
                self.goals,
                self.goal_tolerance,
            )
            self.robots.append(robot)
            self._tracks[spec.name] = [(0.0, veh.x, veh.y, veh.heading)]

    def _schedule_events(self) -> None:
        """Failures go to their robots; obstacles wait in time order for :meth:`tick`."""
        by_name = {r.name: r for r in self.robots}
        self._obstacle_events: list[ObstacleEvent] = []
        for ev in self.scenario.events:
            if isinstance(ev, FailEvent):
                if ev.at is not None:
                    by_name[ev.robot].fail_at = ev.at
                elif ev.on_goal is not None:
                    by_name[ev.robot].fail_on_goal.add(ev.on_goal)
            else:
                self._obstacle_events.append(ev)
        self._obstacle_events.sort(key=lambda e: e.at)
        sc = self.scenario
        self._amendments = [(i, sc.amendments[i]) for i in sc.amendment_order()]

    def planner_params(self) -> PlannerParams:
        """The mission planner's parameters for this run (see ``docs/simulation.md``).

        Its searches stop by their own iteration patience (``stopping=None``), not by a rule on
        the wall clock: a plan is reproducible for a seed and costs what the search needs, not
        a share of ``sim.plan_time_limit``, which stays a safety cap.
        """
        return PlannerParams(
            time_limit=self.params.plan_time_limit, seed=self.scenario.seed, stopping=None
        )

    def _build_base(self, specs: list[SimRobotSpec], shared: SharedMap) -> BaseStation:
        """The base station: the mission, the shared map's replica, the path planners (from
        the cost provider factory) and the mission planner."""
        sc = self.scenario
        assert sc.mission is not None
        mission = parse_mission(
            sc.mission, robots=sc.robot_names, goals=sc.goal_names, source="scenario mission"
        )
        return BaseStation(
            mission,
            sc.mission,
            [s.name for s in specs],
            robot_speeds(sc),
            self.goals,
            start_positions(sc),
            self.transport,
            shared,
            Metric.parse(sc.metric) if sc.metric else Metric(),
            self.planner_params(),
            goal_tolerance=self.goal_tolerance,
            cost_factory=self.cost_factory,
            hysteresis=(self.params.hysteresis_rel, self.params.hysteresis_abs),
        )

    def _connect(self) -> None:
        """Open the transport, set the base and the robots up, and make the first plan."""
        self.transport.setup()
        try:
            self.base.setup()
        except ValueError as exc:
            raise InputError(f"{self.scenario.name}: {exc}") from None
        for r in self.robots:
            r.setup()
        self.transport.deliver()
        self.base.replan(0.0, "start")
        self.transport.deliver()

    def _start_clocks(self, setup_seconds: float) -> None:
        """The parts' next deadlines, the status and the timing table."""
        self._next_path = self.params.path_period
        self._next_mission = self.params.mission_period
        self._idle_since: float | None = None
        self.status = SimStatus.RUNNING
        self.timing = {"setup": setup_seconds, **dict.fromkeys(TIMED_PARTS, 0.0)}

    def shutdown(self) -> None:
        """Close the transport and the navigators."""
        for r in self.robots:
            r.shutdown()
        self.base.shutdown()
        self.transport.shutdown()

    # -- the step ----------------------------------------------------------------------------

    def _bodies(self) -> FArr:
        out = np.zeros((len(self.robots), 5))
        for i, r in enumerate(self.robots):
            v = r.vehicle
            out[i] = (v.x, v.y, v.heading, v.params.half_length, v.params.half_width)
        return out

    def _collect_events(self) -> None:
        new: list[dict[str, Any]] = []
        if self.base.events:
            new.extend(self.base.events)
            self.base.events.clear()
        for r in self.robots:
            if r.notes:
                new.extend(r.notes)
                r.notes.clear()
        for e in new:
            self._log(e)

    def _log(self, e: dict[str, Any]) -> None:
        e.setdefault("time", round(self.time, 3))
        self.events.append(e)
        for o in self.observers:
            o.on_event(e)

    def tick(self) -> SimStatus:
        """Simulate one navigator period; returns the status."""
        if self.status is not SimStatus.RUNNING:
            return self.status
        p = self.params
        dt = p.dt
        self.time = t = round(self.time + dt, 9)
        self.steps += 1
        while self._obstacle_events and self._obstacle_events[0].at <= t:
            ev = self._obstacle_events.pop(0)
            added = self.world.add(ev.shape)
            self.truth[added] = 1
            self._log({"event": "obstacle_appeared", "time": t, "cells": int(added.sum())})
            # a robot the obstacle lands on is trapped: it is failed (its visits re-planned
            # among the others) instead of idling inside the obstacle until max_time
            for r in self.robots:
                if r.state is not RobotState.FAILED and self._in_obstacle(r):
                    r.fail(t)
                    self._log({"event": "robot_trapped", "time": t, "robot": r.name})
        while self._amendments and self._amendments[0][1].time <= t + 1e-9:
            self._amend(*self._amendments.pop(0), t)
        bodies = self._bodies()
        idx = np.arange(len(self.robots))
        for i, r in enumerate(self.robots):
            r.perceive(self.truth, t, bodies[idx != i])
        self.transport.deliver()
        for r in self.robots:
            r.tick(t, dt)
        self.transport.deliver()
        if t + 1e-9 >= self._next_path:
            self._next_path += p.path_period
            cells_before = self.base.map_cells_changed
            self.base.path_tick(t)
            if self.base.map_cells_changed > cells_before:
                self._log(
                    {
                        "event": "map_update",
                        "time": t,
                        "cells": self.base.map_cells_changed - cells_before,
                    }
                )
            self.transport.deliver()
        if t + 1e-9 >= self._next_mission:
            self._next_mission += p.mission_period
            self.base.mission_tick(t)
            self.transport.deliver()
        self._check_safety(t)
        self._collect_events()
        for r in self.robots:
            v = r.vehicle
            self._tracks[r.name].append((t, *v.display_pose))
        if self.record_frames and t + 1e-9 >= self._next_frame:
            self._frame()
        for o in self.observers:
            o.on_step(self)
        self._check_end(t)
        return self.status

    def _amend(self, k: int, a: AmendmentSpec, t: float) -> None:
        """Scheduled amendment ``k`` (the robots learn its new goals' positions with it)."""
        self._apply_amendment(
            a.mission, {g.name: g.position for g in a.goals}, f"amendments.{k}.mission"
        )

    def amend(
        self,
        mission: str,
        goals: dict[str, tuple[float, float]] | None = None,
        *,
        source: str = "<mission>",
    ) -> str | None:
        """The operator amends the mission now, between steps (:meth:`BaseStation.amend`; the
        robots learn the new goals' positions with it). Returns ``None`` when it was taken,
        else the refusal's message (the command line's; the mission is then untouched)."""
        refusal = self._apply_amendment(mission, dict(goals or {}), source)
        self._collect_events()
        return refusal

    def _apply_amendment(
        self, mission: str, new: dict[str, tuple[float, float]], source: str
    ) -> str | None:
        """:meth:`amend` without logging its events yet (the step logs them)."""
        tol = {g: self.params.goal_tolerance for g in new}
        t = self.time
        taken = self.base.amend(mission, new, t, tol, source=source)
        if taken:
            for g, xy in new.items():
                self.goals.setdefault(g, xy)
                self.goal_tolerance.setdefault(g, tol[g])
        refusal = None
        if not taken:
            refused = [e for e in self.base.events if e.get("event") == "amendment_refused"]
            refusal = str(refused[-1]["error"]) if refused else "the amendment was refused"
        self.transport.deliver()
        return refusal

    def fail_robot(self, name: str) -> None:
        """Fail robot ``name`` now, where it stands (the operator's "fail this robot"): its
        visits are re-planned among the others, as for a scheduled failure.

        Raises
        ------
        KeyError
            No robot has that name.
        """
        robot = {r.name: r for r in self.robots}[name]
        if robot.state is RobotState.FAILED:
            return
        robot.fail(self.time)
        self._log({"event": "robot_failed_by_operator", "time": self.time, "robot": name})
        self.transport.deliver()
        self._collect_events()

    def _frame(self) -> None:
        self._next_frame = self.time + self.params.frame_period
        self.frames.append(
            Frame(
                time=self.time,
                poses={r.name: r.vehicle.display_pose for r in self.robots},
                states={r.name: r.state.value for r in self.robots},
                routes={k: list(v) for k, v in self.base.routes.items()},
                known=self.discovered(),
                reached=frozenset(str(x["goal"]) for x in self.base.reached),
                paths=self.base.current_paths(),
            )
        )

    def discovered(self) -> npt.NDArray[np.bool_]:
        """The true obstacle cells some robot has seen (or knew from the prior), fine raster."""
        seen = np.zeros(self.world.shape, dtype=bool)
        for r in self.robots:
            seen |= r.local == K.OBSTACLE
        out: npt.NDArray[np.bool_] = seen & (self.truth != 0)
        return out

    def _in_obstacle(self, r: Robot) -> bool:
        """Whether the robot's body overlaps an obstacle of the true world."""
        return body_in_obstacle(self.world, self.truth, r.vehicle)

    def _check_safety(self, t: float) -> None:
        for r in self.robots:
            v = r.vehicle
            if r.state is not RobotState.FAILED and self._in_obstacle(r):
                self.collisions += 1
                if self.collisions <= 20:
                    self._log(
                        {"event": "collision", "time": t, "robot": r.name, "x": v.x, "y": v.y}
                    )
        n = len(self.robots)
        for i in range(n):
            a = self.robots[i].vehicle
            for j in range(i + 1, n):
                b = self.robots[j].vehicle
                if math.hypot(a.x - b.x, a.y - b.y) > a.params.radius + b.params.radius + 5:
                    continue
                gap = rects_gap(
                    (a.x, a.y, a.heading, a.params.half_length, a.params.half_width),
                    (b.x, b.y, b.heading, b.params.half_length, b.params.half_width),
                )
                self.min_gap = min(self.min_gap, gap)
                if gap < self.params.safety_gap:
                    self.close_calls += 1
                    if self.close_calls <= 20:
                        self._log(
                            {
                                "event": "too_close",
                                "time": t,
                                "robots": [self.robots[i].name, self.robots[j].name],
                                "gap": gap,
                            }
                        )

    def _check_end(self, t: float) -> None:
        base = self.base
        if base.complete_time is not None:
            self.status = SimStatus.SUCCESS
            return
        alive = [r for r in self.robots if r.state is not RobotState.FAILED]
        idle = all(base.assigned.get(r.name) is None for r in alive) and not base.waiting
        if idle and not (self._amendments and alive):  # an amendment to come may bring work
            if self._idle_since is None:
                self._idle_since = t
            elif t - self._idle_since >= self.params.mission_period + self.params.dt:
                self.status = SimStatus.FAILURE
                return
        else:
            self._idle_since = None
        if t >= self.params.max_time - 1e-9:
            self.status = SimStatus.FAILURE

    # -- the whole run ----------------------------------------------------------------------

    def run(self) -> RunResult:
        """Set up (if needed), simulate to the end, shut down; the result."""
        if self.status is SimStatus.INVALID:
            self.setup()
        while self.tick() is SimStatus.RUNNING:
            pass
        result = self.result()
        self.shutdown()
        for o in self.observers:
            o.on_end(result)
        return result

    def result(self) -> RunResult:
        """The result so far."""
        base, sc = self.base, self.scenario
        for r in self.robots:
            for k, v in r.timing.items():
                self.timing[k] = self.timing.get(k, 0.0) + v
                r.timing[k] = 0.0
        for k, v in base.timing.items():
            self.timing[k] = self.timing.get(k, 0.0) + v
            base.timing[k] = 0.0
        wall = _time.perf_counter() - self._t_wall0
        self.timing["other"] = max(
            0.0, wall - sum(self.timing.get(k, 0.0) for k in TIMED_PARTS if k != "other")
        )
        completed = self.status is SimStatus.SUCCESS
        unreachable: list[str] = []
        if not completed and base.last_plan is not None:
            unreachable = list(dict.fromkeys(u.goal for u in base.last_plan.unreachable))
        mission_time = base.complete_time if base.complete_time is not None else self.time
        counts: dict[str, int] = {}
        for e in self.events:
            counts[str(e["event"])] = counts.get(str(e["event"]), 0) + 1
        summary: dict[str, Any] = {
            "scenario": sc.name,
            "completed": completed,
            "mission_time": round(mission_time, 3),
            "goals_reached": [dict(g) for g in base.reached],
            "distance": {r.name: round(r.vehicle.odometer, 3) for r in self.robots},
            "failed_robots": sorted(base.failed),
            "unreachable": unreachable,
            "replans": base.replans,
            "mission": sc.mission,
            "metric": (Metric.parse(sc.metric) if sc.metric else Metric()).name,
            "seed": sc.seed,
            "sim_time": round(self.time, 3),
            "wall_time": round(wall, 3),
            "collisions": self.collisions,
            "too_close": self.close_calls,
            "min_gap": None if not math.isfinite(self.min_gap) else round(self.min_gap, 3),
            "event_counts": counts,
            "amendments": [dict(a) for a in base.amendments],
        }
        world = WorldRecord(
            truth=self.world.occupancy.copy(),
            origin=self.world.origin,
            resolution=self.world.resolution,
            polygons=[list(p) for p in self.world.polygons],
            known=base.shared.raw.astype(bool),
            discovered=self.discovered(),
            prior=self.prior_coarse.copy(),
            map_resolution=self.params.map_resolution,
        )
        robots = [
            RobotRecord(s.name, s.kind, s.body[0], s.body[1], s.sensor_range, s.sensor_fov)
            for s in (self.robot_specs[r.name] for r in self.robots)
        ]
        return RunResult(
            scenario=sc.name,
            description=sc.description or "",
            summary=RunSummary.from_dict(summary),
            events=list(self.events),
            robots=robots,
            goals=dict(self.goals),
            world=world,
            tracks={k: np.array(v) for k, v in self._tracks.items()},
            routes={k: list(v) for k, v in base.routes.items()},
            paths=base.current_paths() if not completed else {},
            final_poses={r.name: r.vehicle.display_pose for r in self.robots},
            states={r.name: r.state.value for r in self.robots},
            frames=list(self.frames),
            timing=dict(self.timing),
            sim_time=self.time,
            wall_time=wall,
        )
