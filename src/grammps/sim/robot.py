"""A simulated robot: vehicle, perception sensor, own perceived map, navigator, Intercom side.

The robot talks to the rest of the system only through its transport: it publishes its pose,
its map updates, its arrival at goals and its health, and it receives assignments, votes, the
others' poses and footprint clears.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import numpy.typing as npt

from grammps.intercom.mapping import MapPublisher, cells_in_polygon
from grammps.intercom.messages import (
    ArcSet,
    Assignment,
    ClearFootprint,
    GoalArrival,
    Message,
    Pose,
    RobotStatus,
    Votes,
)
from grammps.intercom.stop_wait import StopAndWait, StopState
from grammps.intercom.transport import Transport
from grammps.sim import _kernels as K
from grammps.sim.navigator import LocalNavigator, NavigatorView
from grammps.sim.vehicle import STOP, Command, Vehicle, VehicleParams

__all__ = ["Robot", "RobotState", "Sensor"]

FArr = npt.NDArray[np.float64]
BArr = npt.NDArray[np.bool_]
I8Arr = npt.NDArray[np.int8]
U8Arr = npt.NDArray[np.uint8]


class RobotState(StrEnum):
    """What a robot is doing."""

    IDLE = "idle"  # nothing assigned
    DRIVING = "driving"
    STOPPED = "stopped"  # stop-and-wait for a higher-priority robot
    AT_GOAL = "at_goal"  # arrived, waiting for the next assignment (or for others)
    BLOCKED = "blocked"  # the navigator found no safe arc
    FAILED = "failed"


@dataclass(frozen=True)
class Sensor:
    """A ray-casting range sensor: ``range`` metres, field of view ``fov`` radians."""

    range: float
    fov: float

    def __post_init__(self) -> None:
        if not self.range > 0:
            raise ValueError("sensor range must be > 0")
        if not 0 < self.fov <= 2 * math.pi + 1e-9:
            raise ValueError("sensor field of view must be in (0, 2 pi]")


class Robot:
    """One robot of the simulation (a Behaviour: ``setup``, ``tick``, ``shutdown``).

    Parameters
    ----------
    name, priority
        Its name and stop-and-wait priority (smaller = higher).
    vehicle
        Its vehicle (pose and kinematics).
    sensor
        Its sensor.
    navigator
        Its local navigator.
    transport
        Its link to the rest of the system.
    prior
        The fine obstacle cells it knows at the start (the world raster's shape).
    origin, resolution, factor
        The fine raster's placement, and fine cells per shared-map cell.
    stop_distance
        Stop-and-wait distance.
    """

    def __init__(
        self,
        name: str,
        priority: int,
        vehicle: Vehicle,
        sensor: Sensor,
        navigator: LocalNavigator,
        transport: Transport,
        prior: BArr,
        origin: tuple[float, float],
        resolution: float,
        factor: int,
        stop_distance: float,
        goal_positions: dict[str, tuple[float, float]],
        goal_tolerance: dict[str, float],
    ) -> None:
        self.name = name
        self.priority = priority
        self.vehicle = vehicle
        self.sensor = sensor
        self.navigator = navigator
        self.transport = transport
        self.origin = origin
        self.resolution = resolution
        self.factor = factor
        self.local: I8Arr = np.where(prior, K.OBSTACLE, K.UNKNOWN).astype(np.int8)
        rows, cols = prior.shape
        self._coarse_shape = (-(-rows // factor), -(-cols // factor))
        self.publisher = MapPublisher(name, self._coarse_shape, factor)
        self.stop_wait = StopAndWait(name, priority, stop_distance)
        self.goal_positions = goal_positions
        self.goal_tolerance = goal_tolerance
        self.state = RobotState.IDLE
        self.goal: str | None = None
        self.route: list[str] = []
        self.votes: FArr | None = None
        self.others: dict[str, Pose] = {}
        self.fail_at: float | None = None
        self.fail_on_goal: set[str] = set()
        self.arrived: str | None = None
        self.still_since: float | None = 0.0
        self.command: Command = STOP
        self.seen_blocks = 0
        self.timing = {"perception": 0.0, "navigator": 0.0}
        self.notes: list[dict[str, object]] = []  # events for the observers
        self._stamp = np.zeros(self._coarse_shape[0] * self._coarse_shape[1], dtype=np.int64)
        self._dirty = np.zeros_like(self._stamp)
        self._tag = 0
        self._last_look = (-math.inf, math.nan, math.nan, math.nan)
        #: a robot standing still looks this often (a moving one every cycle)
        self.still_look_period = 0.6

    # -- life cycle ------------------------------------------------------------------------

    def setup(self) -> None:
        """Build the arc set, subscribe, and announce the arcs and the first pose."""
        arcs = self.navigator.setup(self.vehicle.params)
        geometry = [
            [
                _wrap(a.direction + (math.pi if a.reverse else 0.0)),
                -a.curvature if a.reverse else a.curvature,
                a.length,
            ]
            for a in arcs
        ]
        self.transport.subscribe("assign", self._on_assign)
        self.transport.subscribe(f"votes/{self.name}", self._on_votes)
        self.transport.subscribe("pose", self._on_pose)
        self.transport.subscribe("map", self._on_map)
        self.transport.publish("arcs", ArcSet(self.name, 0.0, arcs=geometry))
        self._publish_pose(0.0)

    def shutdown(self) -> None:
        """Shut the navigator down."""
        self.navigator.shutdown()

    # -- messages ----------------------------------------------------------------------------

    def _on_assign(self, m: Message) -> None:
        assert isinstance(m, Assignment)
        if m.robot != self.name or self.state is RobotState.FAILED:
            return
        self.route = list(m.route)
        if m.goal is not None and m.goal == self.arrived:
            return  # still holding at the goal just reached (waiting on others)
        if m.goal != self.goal:
            self.votes = None
        self.goal = m.goal
        self.arrived = None
        if self.goal is None:
            self.state = RobotState.IDLE
        elif self.state in (RobotState.IDLE, RobotState.AT_GOAL, RobotState.BLOCKED):
            self.state = RobotState.DRIVING

    def _on_votes(self, m: Message) -> None:
        assert isinstance(m, Votes)
        if m.goal == self.goal:
            self.votes = np.array([math.nan if v is None else v for v in m.votes])

    def _on_pose(self, m: Message) -> None:
        assert isinstance(m, Pose)
        if m.sender != self.name:
            self.others[m.sender] = m

    def _on_map(self, m: Message) -> None:
        if isinstance(m, ClearFootprint):
            self.clear_footprint(m)

    def clear_footprint(self, m: ClearFootprint) -> None:
        """Forget what was mapped under a robot that leaves (every fine cell of the shared
        cells the shared map clears)."""
        res = self.resolution * self.factor
        cells = cells_in_polygon(m.polygon, self._coarse_shape, self.origin, res, 0.75 * res)
        if cells.shape[0] == 0:
            return
        f = self.factor
        for r, c in cells.tolist():
            self.local[r * f : (r + 1) * f, c * f : (c + 1) * f] = K.UNKNOWN
        self.publisher.forget(cells)

    # -- the cycle --------------------------------------------------------------------------

    def perceive(self, truth: U8Arr, t: float, bodies: FArr) -> None:
        """Look (unless stopped for another robot) and publish what changed.

        ``truth`` is the world raster (non-zero = obstacle) and ``bodies`` the other robots'
        true bodies (rows ``x, y, heading, half_length, half_width``).
        """
        if self.state in (RobotState.STOPPED, RobotState.FAILED):
            return
        v = self.vehicle
        lt, lx, ly, lh = self._last_look
        if (
            t - lt < self.still_look_period
            and abs(v.x - lx) < 0.02
            and abs(v.y - ly) < 0.02
            and abs(v.heading - lh) < 1e-3
        ):
            return  # standing still: look again a little later
        self._last_look = (t, v.x, v.y, v.heading)
        t0 = _time.perf_counter()
        self._tag += 1
        n = K.perceive(
            truth,
            bodies,
            self.local,
            v.x,
            v.y,
            v.heading,
            self.sensor.fov,
            self.sensor.range,
            self.origin[0],
            self.origin[1],
            self.resolution,
            self.factor,
            self._stamp,
            self._tag,
            self._dirty,
        )
        if n:
            upd = self.publisher.update(self.local == K.OBSTACLE, self._dirty[:n].copy(), t)
            if upd is not None:
                self.transport.publish("map", upd)
                self.seen_blocks += len(upd.cells)
        self.timing["perception"] += _time.perf_counter() - t0

    def fail(self, t: float) -> None:
        """The robot breaks down where it stands."""
        if self.state is RobotState.FAILED:
            return
        self.state = RobotState.FAILED
        self.vehicle.speed = 0.0
        self.command = STOP
        self.transport.publish("status", RobotStatus(self.name, t, robot=self.name, state="failed"))
        self._publish_pose(t)

    def tick(self, t: float, dt: float) -> None:
        """One navigator cycle: stop-and-wait, navigate, drive, check arrival, share the pose."""
        if self.state is RobotState.FAILED:
            return
        if self.fail_at is not None and t >= self.fail_at:
            self.fail(t)
            return
        t0 = _time.perf_counter()
        me = self._pose_message(t)
        decision = self.stop_wait.update(me, self.others)
        if decision.changed and decision.state is StopState.STOPPED:
            self.notes.append(
                {"event": "stop", "robot": self.name, "for": decision.because, "time": t}
            )
        if decision.changed and decision.state is StopState.GO:
            self.notes.append({"event": "resume", "robot": self.name, "time": t})
            self._clear_self(t)
        if decision.state is StopState.STOPPED:
            if self.state is not RobotState.AT_GOAL:
                self.state = RobotState.STOPPED
            self.command = STOP
        elif self.state is RobotState.STOPPED:
            self.state = RobotState.DRIVING if self.goal is not None else RobotState.IDLE
        if self.state in (RobotState.DRIVING, RobotState.BLOCKED) and self.goal is not None:
            view = NavigatorView(
                t,
                self.vehicle.pose,
                self.vehicle.speed,
                self.local,
                self.origin,
                self.resolution,
                self.goal_positions[self.goal],
                self.votes,
                self.goal_tolerance[self.goal],
                self._near_bodies(),
            )
            self.command = self.navigator.tick(view)
            blocked = self.command.speed == 0.0
            self.state = RobotState.BLOCKED if blocked else RobotState.DRIVING
        elif self.state is not RobotState.STOPPED:
            self.command = STOP
        was_still = abs(self.vehicle.speed) < 0.05 and abs(self.command.speed) < 1e-9
        if self.still_since is not None and not was_still and self.command.speed != 0.0:
            if t - self.still_since >= 1.0:
                self._clear_self(t)
            self.still_since = None
        self.vehicle.step(self.command, dt)
        self._mark_body_free()
        if abs(self.vehicle.speed) < 0.05 and self.still_since is None:
            self.still_since = t
        self.timing["navigator"] += _time.perf_counter() - t0
        self._check_arrival(t)
        self._publish_pose(t)

    def _near_bodies(self) -> FArr:
        """The other robots' bodies from their shared poses (rows ``x, y, heading, hl, hw``),
        those within reach of this robot's arcs."""
        v = self.vehicle
        reach = 3.0 * v.params.length + 3.0 * v.params.max_speed
        rows = [
            (p.x, p.y, p.heading, p.length / 2, p.width / 2)
            for p in self.others.values()
            if math.hypot(p.x - v.x, p.y - v.y) < reach + p.radius
        ]
        return np.array(rows, dtype=np.float64).reshape(-1, 5)

    def _mark_body_free(self) -> None:
        """The cells under the body are free (the robot is there): what was unknown is known."""
        v = self.vehicle
        K.mark_footprint(
            self.local,
            K.UNKNOWN,
            K.FREE,
            self.origin[0],
            self.origin[1],
            self.resolution,
            v.x,
            v.y,
            v.heading,
            v.params.half_length,
            v.params.half_width,
        )

    def _clear_self(self, t: float) -> None:
        poly = [[float(a), float(b)] for a, b in self.vehicle.footprint()]
        msg = ClearFootprint(self.name, t, polygon=poly)
        self.clear_footprint(msg)
        self.transport.publish("map", msg)

    def _check_arrival(self, t: float) -> None:
        g = self.goal
        if g is None or self.arrived == g:
            return
        gx, gy = self.goal_positions[g]
        if math.hypot(self.vehicle.x - gx, self.vehicle.y - gy) <= self.goal_tolerance[g]:
            self.arrived = g
            self.state = RobotState.AT_GOAL
            self.command = STOP
            self.transport.publish("status", GoalArrival(self.name, t, robot=self.name, goal=g))
            if g in self.fail_on_goal:
                self.fail_on_goal.discard(g)
                self.notes.append(
                    {"event": "scheduled_failure", "robot": self.name, "goal": g, "time": t}
                )
                self.fail(t)

    def _pose_message(self, t: float) -> Pose:
        v = self.vehicle
        moving = self.state is not RobotState.FAILED and (
            # a blocked robot is not moving: whoever waits for it may go (else both would wait)
            abs(v.speed) > 0.05 or self.state is RobotState.DRIVING
        )
        return Pose(
            self.name,
            t,
            x=v.x,
            y=v.y,
            heading=v.heading,
            speed=v.speed,
            moving=moving,
            priority=self.priority,
            radius=v.params.radius,
            length=v.params.length,
            width=v.params.width,
        )

    def _publish_pose(self, t: float) -> None:
        self.transport.publish("pose", self._pose_message(t))

    @property
    def params(self) -> VehicleParams:
        """The vehicle's parameters."""
        return self.vehicle.params


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
