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
    MapUpdate,
    Message,
    Pose,
    RobotStatus,
    Votes,
)
from grammps.intercom.stop_wait import StopAndWait, StopState
from grammps.intercom.transport import Transport
from grammps.sim import _kernels as K
from grammps.sim.navigator import LocalNavigator, NavigatorView, body_cells
from grammps.sim.vehicle import STOP, Command, Vehicle, VehicleParams

__all__ = ["HEARD", "Robot", "RobotState", "Sensor"]

FArr = npt.NDArray[np.float64]
BArr = npt.NDArray[np.bool_]
I8Arr = npt.NDArray[np.int8]
U8Arr = npt.NDArray[np.uint8]

#: a cell of a robot's own map that other robots reported as an obstacle (their claims in the
#: shared map), and that it has not seen itself: an obstacle to its navigator (codes from
#: :data:`~grammps.sim._kernels.OBSTACLE` up are), but not a claim it makes
HEARD = np.int8(K.OBSTACLE + 1)


class RobotState(StrEnum):
    """What a robot is doing."""

    IDLE = "idle"  # nothing assigned
    ASIDE = "aside"  # nothing assigned, moving out of the others' way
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
        self._prior = np.asarray(prior, dtype=bool)
        rows, cols = prior.shape
        self._coarse_shape = (-(-rows // factor), -(-cols // factor))
        #: the other robots' obstacle claims per shared-map cell (one bit per sender)
        self._heard = np.zeros(self._coarse_shape, dtype=np.int64)
        self._heard_bits: dict[str, int] = {}
        self.publisher = MapPublisher(name, self._coarse_shape, factor)
        self.stop_wait = StopAndWait(name, priority, stop_distance)
        self.goal_positions = goal_positions
        self.goal_tolerance = goal_tolerance
        self.state = RobotState.IDLE
        self.goal: str | None = None
        #: with no goal: where to stand out of the others' way (None: where it is)
        self.aside: tuple[float, float] | None = None
        #: how close to ``aside`` is there
        self.aside_tolerance = 0.5
        self.route: list[str] = []
        self.votes: FArr | None = None
        self.others: dict[str, Pose] = {}
        self.failed_others: set[str] = set()
        self.fail_at: float | None = None
        self.fail_on_goal: set[str] = set()
        self.arrived: str | None = None
        self.still_since: float | None = 0.0
        self.command: Command = STOP
        self.seen_blocks = 0
        #: wall seconds per part (see :data:`grammps.sim.loop.TIMED_PARTS`)
        self.timing = {"perception": 0.0, "map sharing": 0.0, "navigator": 0.0, "vehicle": 0.0}
        self.notes: list[dict[str, object]] = []  # events for the observers
        self._stamp = np.zeros(self._coarse_shape[0] * self._coarse_shape[1], dtype=np.int64)
        self._dirty = np.zeros_like(self._stamp)
        self._tag = 0
        self._last_look = (-math.inf, math.nan, math.nan, math.nan)
        #: how many times the sensor has looked (a standing robot looks less often)
        self.looks = 0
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
        self.transport.subscribe("status", self._on_status)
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
        aside = None
        if m.goal is None and m.aside is not None and len(m.aside) == 2:
            aside = (float(m.aside[0]), float(m.aside[1]))
        self.aside = aside if aside is not None and not self._near(aside) else None
        if self.goal is None:
            self.state = RobotState.IDLE if self.aside is None else RobotState.ASIDE
        elif self.state in (
            RobotState.IDLE,
            RobotState.ASIDE,
            RobotState.AT_GOAL,
            RobotState.BLOCKED,
        ):
            self.state = RobotState.DRIVING

    def _near(self, point: tuple[float, float]) -> bool:
        v = self.vehicle
        return math.hypot(v.x - point[0], v.y - point[1]) <= self.aside_tolerance

    def _on_votes(self, m: Message) -> None:
        assert isinstance(m, Votes)
        if m.goal == self.goal:
            self.votes = np.array([math.nan if v is None else v for v in m.votes])

    def _on_pose(self, m: Message) -> None:
        assert isinstance(m, Pose)
        if m.sender != self.name:
            self.others[m.sender] = m

    def _on_status(self, m: Message) -> None:
        if isinstance(m, RobotStatus) and m.state == "failed" and m.robot != self.name:
            self.failed_others.add(m.robot)

    def _on_map(self, m: Message) -> None:
        t0 = _time.perf_counter()
        if isinstance(m, ClearFootprint):
            self.clear_footprint(m)
        elif isinstance(m, MapUpdate) and m.sender != self.name:
            self._hear(m)
        self.timing["map sharing"] += _time.perf_counter() - t0

    def _hear(self, m: MapUpdate) -> None:
        """Another robot's claims: its obstacles are obstacles here too where this robot has
        seen nothing itself (so it never backs into a wall only the others saw)."""
        bit = self._heard_bits.setdefault(m.sender, len(self._heard_bits) % 63)
        mask = np.int64(1) << np.int64(bit)
        rows, cols = self._coarse_shape
        f = self.factor
        for (r, c), obstacle in zip(m.cells, m.obstacle, strict=False):
            if not (0 <= r < rows and 0 <= c < cols):
                continue
            before = self._heard[r, c] != 0
            self._heard[r, c] = self._heard[r, c] | mask if obstacle else self._heard[r, c] & ~mask
            after = self._heard[r, c] != 0
            if before != after:
                blk = self.local[r * f : (r + 1) * f, c * f : (c + 1) * f]
                if after:
                    blk[blk == K.UNKNOWN] = HEARD
                else:
                    blk[blk == HEARD] = K.UNKNOWN

    def clear_footprint(self, m: ClearFootprint) -> None:
        """Forget what was mapped under a robot that leaves (every fine cell of the shared
        cells the shared map clears, but the prior's obstacles), and what was heard there."""
        res = self.resolution * self.factor
        cells = cells_in_polygon(m.polygon, self._coarse_shape, self.origin, res, 0.75 * res)
        if cells.shape[0] == 0:
            return
        f = self.factor
        for r, c in cells.tolist():
            win = (slice(r * f, (r + 1) * f), slice(c * f, (c + 1) * f))
            self.local[win] = np.where(self._prior[win], K.OBSTACLE, K.UNKNOWN)
        self._heard[cells[:, 0], cells[:, 1]] = 0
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
        self.looks += 1
        t0 = _time.perf_counter()
        self._tag += 1
        shields = self._shields(t)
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
        for rs, cs, inside, before in shields:
            # a ray that ends on another robot saw the robot, not the ground: leave the cell
            # as it was (robots are not terrain, and their bodies never reach the shared map)
            sub = self.local[rs, cs]
            back = inside & (sub == K.OBSTACLE) & (before != K.OBSTACLE)
            sub[back] = before[back]
        t1 = _time.perf_counter()
        self.timing["perception"] += t1 - t0
        if n:
            upd = self.publisher.update(self.local == K.OBSTACLE, self._dirty[:n].copy(), t)
            if upd is not None:
                self.transport.publish("map", upd)
                self.seen_blocks += len(upd.cells)
            self.timing["map sharing"] += _time.perf_counter() - t1

    def _shields(self, t: float) -> list[tuple[slice, slice, BArr, I8Arr]]:
        """The cells under the working robots in sensor range (from their shared poses,
        grown by a cell and by how far each may have moved since), with their states now."""
        v = self.vehicle
        out: list[tuple[slice, slice, BArr, I8Arr]] = []
        for name, p in self.others.items():
            if name in self.failed_others:
                continue  # a broken-down robot stays where it is: an obstacle like any other
            if math.hypot(p.x - v.x, p.y - v.y) > self.sensor.range + p.radius + 1.0:
                continue
            grow = self.resolution + abs(p.speed) * max(0.0, t - p.time)
            body = (p.x, p.y, p.heading, p.length / 2, p.width / 2)
            cells = body_cells(self.local.shape, self.origin, self.resolution, body, grow)
            if cells is not None:
                rs, cs, inside = cells
                out.append((rs, cs, inside, self.local[rs, cs].copy()))
        return out

    def fail(self, t: float) -> None:
        """The robot breaks down where it stands."""
        if self.state is RobotState.FAILED:
            return
        self.state = RobotState.FAILED
        self.vehicle.halt()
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
        yielding = self.goal is None and self.aside is not None
        decision = self.stop_wait.update(me, self.others, yielding=yielding)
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
            self.state = (
                RobotState.DRIVING
                if self.goal is not None
                else RobotState.ASIDE
                if self.aside is not None
                else RobotState.IDLE
            )
        target = self._target()
        braking = self.state is RobotState.STOPPED and abs(self.vehicle.speed) > 0.05
        if (
            self.state in (RobotState.DRIVING, RobotState.BLOCKED, RobotState.ASIDE) or braking
        ) and target is not None:
            point, tolerance, votes = target
            view = NavigatorView(
                t,
                self.vehicle.pose,
                self.vehicle.speed,
                self.local,
                self.origin,
                self.resolution,
                point,
                votes,
                tolerance,
                self._near_bodies(),
                aside=self.goal is None,
            )
            self.command = self.navigator.tick(view)
            if braking:
                # stopping for another robot: brake along the arc the navigator finds safe
                self.command = Command(0.0, self.command.curvature, self.command.direction)
            elif self.goal is not None:
                blocked = self.command.speed == 0.0
                self.state = RobotState.BLOCKED if blocked else RobotState.DRIVING
        elif self.state is not RobotState.STOPPED:
            self.command = STOP
        was_still = abs(self.vehicle.speed) < 0.05 and abs(self.command.speed) < 1e-9
        if self.still_since is not None and not was_still and self.command.speed != 0.0:
            if t - self.still_since >= 1.0:
                self._clear_self(t)
            self.still_since = None
        t1 = _time.perf_counter()
        self.timing["navigator"] += t1 - t0
        self.vehicle.step(self.command, dt)
        self._mark_body_free()
        if abs(self.vehicle.speed) < 0.05 and self.still_since is None:
            self.still_since = t
        self.timing["vehicle"] += _time.perf_counter() - t1
        self._check_arrival(t)
        if self.goal is None and self.aside is not None and self._near(self.aside):
            self.aside = None  # out of the way: stand here
            self.state = RobotState.IDLE
        self._publish_pose(t)

    def _target(self) -> tuple[tuple[float, float], float, FArr | None] | None:
        """Where the navigator drives: the goal (tolerance, votes), or the point aside."""
        if self.goal is not None:
            if self.goal not in self.goal_positions:
                return None  # a goal an amendment brought, its position still on its way
            return self.goal_positions[self.goal], self.goal_tolerance[self.goal], self.votes
        if self.aside is not None:
            return self.aside, self.aside_tolerance, None
        return None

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
        """The cells under the body are free (the robot is there): what was unknown (or only
        heard of) is known."""
        v = self.vehicle
        for code in (K.UNKNOWN, HEARD):
            K.mark_footprint(
                self.local,
                int(code),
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
        if g is None or self.arrived == g or g not in self.goal_positions:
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

    def pose_message(self, t: float) -> Pose:
        """The robot's pose at ``t`` as it publishes it."""
        return self._pose_message(t)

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
