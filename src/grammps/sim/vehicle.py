"""Simulated vehicles: kinematics per kind, footprints, and the arcs a navigator chooses among.

:class:`Vehicle` is the protocol; two kinds are shipped, :class:`Car` and :class:`Omni`
(:func:`make_vehicle` picks by :attr:`VehicleParams.kind`):

* ``car``: non-holonomic (a bicycle model). It drives forward or backward along circular arcs
  whose curvature is bounded by ``1 / min_turn_radius``; it cannot turn on the spot.
* ``omni``: holonomic. It drives straight in any direction without turning its body (its
  ``heading`` stays put; ``course`` is the direction it drives in).

Speeds change at most by ``accel`` per second (both kinds). Within one step of ``dt`` the
speed moves linearly from its value to the new one (by at most ``accel * dt``), so the distance
is the mean of the two speeds times ``dt``; along that distance an arc is integrated exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

__all__ = [
    "STOP",
    "VEHICLE_KINDS",
    "Arc",
    "Car",
    "Command",
    "Omni",
    "Vehicle",
    "VehicleParams",
    "make_arcs",
    "make_vehicle",
]

FArr = npt.NDArray[np.float64]


@dataclass(frozen=True)
class VehicleParams:
    """A vehicle's body and limits.

    Parameters
    ----------
    kind
        ``"car"`` or ``"omni"``.
    width, length
        Body size in metres (a rectangle, length along the heading).
    max_speed
        Top speed, m/s.
    turn_radius
        Minimum turning radius (cars), metres; 0 for omni robots.
    accel
        Largest change of speed per second, m/s^2.
    """

    kind: str
    width: float
    length: float
    max_speed: float
    turn_radius: float = 0.0
    accel: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("car", "omni"):
            raise ValueError(f"vehicle kind must be 'car' or 'omni', not {self.kind!r}")
        for name in ("width", "length", "max_speed", "accel"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be > 0")
        if self.kind == "car" and not self.turn_radius > 0:
            raise ValueError("a car needs a minimum turning radius > 0")

    @property
    def half_length(self) -> float:
        """Half the body length."""
        return self.length / 2

    @property
    def half_width(self) -> float:
        """Half the body width."""
        return self.width / 2

    @property
    def radius(self) -> float:
        """Radius of the circle around the body."""
        return math.hypot(self.half_length, self.half_width)


@dataclass(frozen=True)
class Command:
    """What the navigator asks of the vehicle for the next step.

    ``speed`` (m/s, negative = backward for cars); ``curvature`` (1/m, > 0 turns left; cars);
    ``direction`` (radians from the heading; omni robots drive that way without turning).
    """

    speed: float = 0.0
    curvature: float = 0.0
    direction: float = 0.0


#: stop
STOP = Command()


@dataclass(frozen=True)
class Arc:
    """One candidate motion, in the robot's frame.

    ``samples`` is ``(k, 4)``: ``s, dx, dy, dheading`` at distances ``s`` along the arc (``dx``
    ahead, ``dy`` left). ``reverse`` arcs are driven backward (cars only).
    """

    curvature: float
    direction: float
    reverse: bool
    samples: FArr = field(repr=False)

    @property
    def length(self) -> float:
        """Length of the arc."""
        return float(self.samples[-1, 0])


def _arc_samples(kappa: float, length: float, step: float, sign: float) -> FArr:
    n = max(2, math.ceil(length / step))
    s = np.linspace(length / n, length, n)
    if abs(kappa) < 1e-9:
        dx, dy, dh = sign * s, np.zeros(n), np.zeros(n)
    else:
        dh = sign * kappa * s
        dx = np.sin(dh) / kappa
        dy = (1 - np.cos(dh)) / kappa
    return np.stack([s, dx, dy, dh], axis=1)


def make_arcs(
    params: VehicleParams, lookahead: float, *, step: float = 0.5, n_arcs: int = 15
) -> list[Arc]:
    """The arc set of a vehicle: forward arcs (and a few backward ones) or straight directions.

    Cars: ``n_arcs`` forward arcs with curvatures evenly spread over ``[-1/R, 1/R]`` and three
    backward arcs (half as long); omni robots: ``2 * n_arcs`` straight lines all around.
    """
    if params.kind == "car":
        kmax = 1.0 / params.turn_radius
        arcs = [
            Arc(float(k), 0.0, False, _arc_samples(float(k), lookahead, step, 1.0))
            for k in np.linspace(-kmax, kmax, n_arcs)
        ]
        arcs += [
            Arc(float(k), 0.0, True, _arc_samples(float(k), lookahead / 2, step, -1.0))
            for k in (-kmax, 0.0, kmax)
        ]
        return arcs
    out = []
    n = 2 * n_arcs
    for i in range(n):
        a = 2 * math.pi * i / n
        if a > math.pi:
            a -= 2 * math.pi
        base = _arc_samples(0.0, lookahead, step, 1.0)
        s = base[:, 0]
        samples = np.stack([s, s * math.cos(a), s * math.sin(a), np.zeros(s.shape)], axis=1)
        out.append(Arc(0.0, a, False, samples))
    return out


@runtime_checkable
class Vehicle(Protocol):
    """A simulated vehicle: its body, its pose and speed, and its motion under a command.

    The simulation makes one per robot (a :data:`VehicleFactory`; shipped: :class:`Car` and
    :class:`Omni`, chosen by the robot's ``kind``). Semantics every implementation keeps
    (``tests/contracts/test_vehicle_contract.py``):

    * :meth:`step` drives for ``dt`` seconds under a :class:`Command`: ``|speed|`` never
      exceeds ``params.max_speed``, and along one course changes by at most
      ``params.accel * dt`` (it never gains more; an omni robot that changes course at once
      keeps only the part of its speed along the new one); the pose moves by the distance
      driven (never more than the larger of the two speeds times ``dt``), and
      :attr:`odometer` grows by exactly that distance.
    * From rest, :data:`STOP` leaves the pose where it is; :meth:`halt` sets the speed to 0
      at once (a breakdown), without moving.
    * :meth:`footprint` is the ``params.length`` x ``params.width`` rectangle centred on
      ``(x, y)``, its length along :attr:`heading`; :attr:`pose` is ``(x, y, heading)`` and
      :attr:`display_pose` ``(x, y, angle)``, the angle to draw the body at.
    """

    @property
    def params(self) -> VehicleParams:
        """Its body and limits."""
        ...

    @property
    def x(self) -> float:
        """Position, metres."""
        ...

    @property
    def y(self) -> float:
        """Position, metres."""
        ...

    @property
    def heading(self) -> float:
        """Direction of the body's length, radians."""
        ...

    @property
    def speed(self) -> float:
        """Current speed along :attr:`course`, m/s (negative: a car backing up)."""
        ...

    @property
    def course(self) -> float:
        """The direction it drives in, radians."""
        ...

    @property
    def odometer(self) -> float:
        """Distance driven so far, metres."""
        ...

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, heading)``."""
        ...

    @property
    def display_pose(self) -> tuple[float, float, float]:
        """``(x, y, angle)`` to draw."""
        ...

    def footprint(self) -> list[tuple[float, float]]:
        """The body's corners, counter-clockwise."""
        ...

    def step(self, cmd: Command, dt: float) -> None:
        """Drive for ``dt`` seconds under ``cmd``."""
        ...

    def halt(self) -> None:
        """Stop at once (a breakdown)."""
        ...


class _Body:
    """Pose, speed, odometer and footprint, shared by the shipped vehicles."""

    kind = ""

    def __init__(self, params: VehicleParams, x: float, y: float, heading: float) -> None:
        if params.kind != self.kind:
            raise ValueError(
                f"{type(self).__name__} needs vehicle kind {self.kind!r}, not {params.kind!r}"
            )
        self.params = params
        self.x = float(x)
        self.y = float(y)
        self.heading = float(heading)
        self.speed = 0.0
        self.odometer = 0.0
        self.course = self.heading

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x, y, heading)``."""
        return (self.x, self.y, self.heading)

    @property
    def display_pose(self) -> tuple[float, float, float]:
        """``(x, y, heading)``."""
        return (self.x, self.y, self.heading)

    def footprint(self) -> list[tuple[float, float]]:
        """The body's corners, counter-clockwise."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        hl, hw = self.params.half_length, self.params.half_width
        return [
            (self.x + c * dx - s * dy, self.y + s * dx + c * dy)
            for dx, dy in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))
        ]

    def halt(self) -> None:
        """Stop at once (a breakdown)."""
        self.speed = 0.0

    def _ramp(self, target: float, dt: float) -> float:
        """Move the speed toward ``target`` by at most ``accel * dt``; the distance driven.

        The speed moves linearly from its value to the new one over the step, so the distance
        is the mean of the two speeds times ``dt`` (see the module docstring).
        """
        dv = self.params.accel * dt
        v0 = self.speed
        v1 = min(target, v0 + dv) if target > v0 else max(target, v0 - dv)
        self.speed = v1
        return 0.5 * (v0 + v1) * dt


class Car(_Body):
    """A car (bicycle model): forward or backward along arcs no tighter than its turning
    radius; it cannot turn on the spot. A :class:`Vehicle`.

    >>> v = Car(VehicleParams("car", 2.0, 4.0, 2.0, turn_radius=5.0), 0.0, 0.0, 0.0)
    >>> v.step(Command(2.0), 1.0)  # from rest: 1 m/s after 1 s, 0.5 m driven
    >>> round(v.x, 6), v.speed
    (0.5, 1.0)
    """

    kind = "car"

    def step(self, cmd: Command, dt: float) -> None:
        """Drive for ``dt`` seconds under ``cmd`` (speed ramps by ``accel``; the curvature is
        clipped to ``1 / turn_radius``; the arc is integrated exactly)."""
        p = self.params
        target = max(-p.max_speed, min(p.max_speed, cmd.speed))
        dist = self._ramp(target, dt)
        kappa = max(-1.0 / p.turn_radius, min(1.0 / p.turn_radius, cmd.curvature))
        if abs(kappa) < 1e-9:
            self.x += dist * math.cos(self.heading)
            self.y += dist * math.sin(self.heading)
        else:
            h1 = self.heading + kappa * dist
            self.x += (math.sin(h1) - math.sin(self.heading)) / kappa
            self.y -= (math.cos(h1) - math.cos(self.heading)) / kappa
            self.heading = _wrap(h1)
        self.course = self.heading if self.speed >= 0 else _wrap(self.heading + math.pi)
        self.odometer += abs(dist)


class Omni(_Body):
    """An omnidirectional robot: drives straight in any direction without turning its body
    (``heading`` stays put; ``course`` is the way it drives). A :class:`Vehicle`.

    An omni robot at rest told to drive left at 1 m/s ends the 1 s step at that speed; its
    speed moved linearly from 0 to 1 over the step, so it covered 0.5 m (the mean speed times
    the step, not 1.0 m: the speed never jumps). Its body does not turn:

    >>> v = Omni(VehicleParams("omni", 1, 1, 1.0, accel=10.0), 0.0, 0.0, 0.0)
    >>> v.step(Command(1.0, 0.0, math.pi / 2), 1.0)
    >>> round(v.x, 6), round(v.y, 6), round(v.heading, 6), round(v.course, 6), v.speed
    (0.0, 0.5, 0.0, 1.570796, 1.0)
    """

    kind = "omni"

    @property
    def display_pose(self) -> tuple[float, float, float]:
        """``(x, y, course)``: drawn facing the way it drives."""
        return (self.x, self.y, self.course)

    def step(self, cmd: Command, dt: float) -> None:
        """Drive for ``dt`` seconds toward ``heading + cmd.direction`` (never backward)."""
        p = self.params
        target = max(0.0, min(p.max_speed, cmd.speed))
        course = _wrap(self.heading + cmd.direction)
        if course != self.course:
            # it changes direction at once, keeping the part of its speed along the new one
            self.speed *= max(0.0, math.cos(course - self.course))
            self.course = course
        dist = self._ramp(target, dt)
        self.x += dist * math.cos(self.course)
        self.y += dist * math.sin(self.course)
        self.odometer += abs(dist)


#: the shipped vehicles by kind
VEHICLE_KINDS: Mapping[str, type[Car] | type[Omni]] = MappingProxyType({"car": Car, "omni": Omni})


def make_vehicle(params: VehicleParams, x: float, y: float, heading: float) -> Vehicle:
    """The shipped vehicle of ``params.kind`` (:class:`Car` or :class:`Omni`) at a pose."""
    return VEHICLE_KINDS[params.kind](params, x, y, heading)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
