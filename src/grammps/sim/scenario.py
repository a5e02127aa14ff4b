"""Simulation scenarios: the true world, what the robots know, the vehicles, scheduled events.

A simulation scenario is a base scenario (:class:`grammps.scenario.Scenario`: robots, goals,
mission, metric) with more fields; ``docs/scenarios.md`` documents every one. Units are metres,
seconds and degrees (headings, fields of view); positions are world ``(x, y)``. Example::

    name: one-car
    seed: 0
    world:
      size: [60, 40]
      obstacles:
        - {type: rect, center: [30, 20], size: [2, 24]}
        - {type: circle, center: [12, 30], radius: 3}
        - {type: polygon, points: [[40, 5], [48, 8], [44, 14]]}
      clutter: {count: 20, radius: [0.6, 1.5]}
    prior: none
    robots:
      - {name: R1, position: [4, 20], heading: 0, kind: car, speed: 2.0}
    goals:
      - {name: G1, position: [50, 30]}
    mission: "R1(G1)"
    events:
      - {type: fail, robot: R1, at: 300}
      - {type: obstacle, at: 20, shape: {type: circle, center: [20, 20], radius: 2}}

Errors name the file and the field (``robots.0.kind: Input should be 'car' or 'omni'``).
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from grammps.errors import InputError
from grammps.scenario import (
    GoalSpec,
    RobotSpec,
    Scenario,
    _Model,
    format_validation_error,
    load_yaml,
)

__all__ = [
    "CircleSpec",
    "ClutterSpec",
    "FailEvent",
    "MapFileSpec",
    "ObstacleEvent",
    "PolygonSpec",
    "PriorSpec",
    "RectSpec",
    "SensorSpec",
    "ShapeSpec",
    "SimGoalSpec",
    "SimParams",
    "SimRobotSpec",
    "SimScenario",
    "WorldSpec",
    "resolve_scenario",
    "shipped_scenarios",
]

Vec2 = tuple[float, float]


def _finite_vec(v: Vec2) -> Vec2:
    if not all(math.isfinite(c) for c in v):
        raise ValueError("coordinates must be finite numbers")
    return v


class CircleSpec(_Model):
    """A disc: ``{type: circle, center: [x, y], radius: r}``."""

    type: Literal["circle"]
    center: Vec2
    radius: float = Field(gt=0, allow_inf_nan=False)

    _c = field_validator("center")(_finite_vec)


class RectSpec(_Model):
    """A rectangle: ``{type: rect, center: [x, y], size: [w, h], angle: deg}`` (angle 0)."""

    type: Literal["rect"]
    center: Vec2
    size: tuple[
        Annotated[float, Field(gt=0, allow_inf_nan=False)],
        Annotated[float, Field(gt=0, allow_inf_nan=False)],
    ]
    angle: float = Field(0.0, allow_inf_nan=False)

    _c = field_validator("center")(_finite_vec)

    def corners(self) -> list[Vec2]:
        """The four corners, counter-clockwise."""
        cx, cy = self.center
        hw, hh = self.size[0] / 2, self.size[1] / 2
        a = math.radians(self.angle)
        ca, sa = math.cos(a), math.sin(a)
        out = []
        for dx, dy in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)):
            out.append((cx + ca * dx - sa * dy, cy + sa * dx + ca * dy))
        return out


class PolygonSpec(_Model):
    """A simple polygon: ``{type: polygon, points: [[x, y], ...]}`` (3 points or more)."""

    type: Literal["polygon"]
    points: list[Vec2] = Field(min_length=3)

    @field_validator("points")
    @classmethod
    def _finite(cls, v: list[Vec2]) -> list[Vec2]:
        for p in v:
            _finite_vec(p)
        return v


#: an obstacle shape, told apart by its ``type``
ShapeSpec = Annotated[CircleSpec | RectSpec | PolygonSpec, Field(discriminator="type")]


class MapFileSpec(_Model):
    """A grid map file: a Moving AI ``.map`` or an occupancy image (``.png``, dark = obstacle).

    ``file`` is relative to the scenario file; ``resolution`` is the side of one map cell (or
    pixel) in metres; ``origin`` the world point of the map's low corner.
    """

    file: str
    resolution: float = Field(1.0, gt=0, allow_inf_nan=False)
    origin: Vec2 = (0.0, 0.0)


class ClutterSpec(_Model):
    """Random rocks: ``count`` polygons with radii drawn from ``radius``, from ``seed``.

    Rocks keep ``clearance`` metres free around every robot's start and every goal; ``region``
    ``[x_min, y_min, x_max, y_max]`` bounds them (default: the whole world less a 1 m border).
    Without ``seed`` the scenario's ``seed`` is used (so ``grammps run --seed N`` reshuffles).
    """

    count: int = Field(ge=0, le=10000)
    radius: tuple[
        Annotated[float, Field(gt=0, allow_inf_nan=False)],
        Annotated[float, Field(gt=0, allow_inf_nan=False)],
    ] = (0.5, 1.5)
    clearance: float = Field(3.0, ge=0, allow_inf_nan=False)
    region: tuple[float, float, float, float] | None = None
    seed: int | None = None

    @model_validator(mode="after")
    def _check(self) -> ClutterSpec:
        if self.radius[0] > self.radius[1]:
            raise ValueError("radius must be [min, max] with min <= max")
        if self.region is not None:
            x0, y0, x1, y1 = self.region
            if not (x0 < x1 and y0 < y1):
                raise ValueError("region must be [x_min, y_min, x_max, y_max] with min < max")
        return self


class WorldSpec(_Model):
    """The true world, which the robots only learn by looking.

    ``size`` ``[width, height]`` (metres, from ``origin``) may be left out when a ``map`` file
    gives it. ``resolution`` is the cell of the simulator's raster of the truth (what the
    sensors ray-cast and collisions are checked on). ``obstacles``, ``map`` and ``clutter`` add
    up. The border of the world is a wall.
    """

    size: Vec2 | None = None
    origin: Vec2 = (0.0, 0.0)
    resolution: float = Field(0.25, gt=0, le=10, allow_inf_nan=False)
    obstacles: list[ShapeSpec] = Field(default_factory=list)
    map: MapFileSpec | None = None
    clutter: ClutterSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> WorldSpec:
        if self.size is None and self.map is None:
            raise ValueError("the world needs a 'size' [width, height] or a 'map' file")
        if self.size is not None and not (self.size[0] > 0 and self.size[1] > 0):
            raise ValueError("size must be [width, height], both > 0")
        return self


class PriorSpec(_Model):
    """What the robots know at the start.

    ``known: none`` (the default: an empty world is assumed), ``known: world`` (the whole
    truth), or ``known: shapes`` with ``obstacles`` listing the known ones (same shapes as the
    world's) and/or a ``map`` file.
    """

    known: Literal["none", "world", "shapes"] = "none"
    obstacles: list[ShapeSpec] = Field(default_factory=list)
    map: MapFileSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> PriorSpec:
        if self.known != "shapes" and (self.obstacles or self.map is not None):
            raise ValueError("prior obstacles or map need 'known: shapes'")
        return self


class SensorSpec(_Model):
    """A range sensor: ``range`` metres and field of view ``fov`` degrees (centred ahead).

    Defaults follow the paper: 2 vehicle lengths, 120 degrees for cars, 360 for omni robots.
    """

    range: float | None = Field(None, gt=0, allow_inf_nan=False)
    fov: float | None = Field(None, gt=0, le=360, allow_inf_nan=False)


class SimRobotSpec(RobotSpec):
    """A simulated robot: a base robot (name, position, speed) with a body and a sensor."""

    kind: Literal["car", "omni"] = "car"
    heading: float = Field(0.0, allow_inf_nan=False)
    width: float | None = Field(None, gt=0, allow_inf_nan=False)
    length: float | None = Field(None, gt=0, allow_inf_nan=False)
    min_turn_radius: float | None = Field(None, gt=0, allow_inf_nan=False)
    sensor: SensorSpec = Field(default_factory=lambda: SensorSpec.model_validate({}))
    priority: int | None = None

    @property
    def body(self) -> tuple[float, float]:
        """``(width, length)``: cars 2 x 4 m, omni robots 0.8 x 0.8 m unless given."""
        if self.kind == "car":
            return (self.width or 2.0, self.length or 4.0)
        return (self.width or 0.8, self.length or 0.8)

    @property
    def turn_radius(self) -> float:
        """Minimum turning radius (cars: default 1.5 vehicle lengths... capped; omni: 0)."""
        if self.kind == "omni":
            return 0.0
        return self.min_turn_radius or 1.25 * self.body[1]

    @property
    def sensor_range(self) -> float:
        """The sensor's range (default 2 vehicle lengths; omni robots at least 4 m)."""
        if self.sensor.range is not None:
            return self.sensor.range
        default = 2.0 * self.body[1]
        return default if self.kind == "car" else max(4.0, default)

    @property
    def sensor_fov(self) -> float:
        """The sensor's field of view in degrees (cars 120, omni 360 by default)."""
        if self.sensor.fov is not None:
            return self.sensor.fov
        return 120.0 if self.kind == "car" else 360.0


class SimGoalSpec(GoalSpec):
    """A goal, reached when a robot's centre comes within ``tolerance`` metres."""

    tolerance: float | None = Field(None, gt=0, allow_inf_nan=False)


class FailEvent(_Model):
    """A robot fails: ``{type: fail, robot: R1, at: 120}`` or ``{..., on_goal: G3}``.

    With ``on_goal`` the robot fails right after reaching that goal (the visit counts).
    """

    type: Literal["fail"]
    robot: str
    at: float | None = Field(None, ge=0, allow_inf_nan=False)
    on_goal: str | None = None

    @model_validator(mode="after")
    def _check(self) -> FailEvent:
        if (self.at is None) == (self.on_goal is None):
            raise ValueError("a fail event needs exactly one of 'at' (a time) and 'on_goal'")
        return self


class ObstacleEvent(_Model):
    """An obstacle appears in the true world at time ``at``: ``{type: obstacle, at, shape}``."""

    type: Literal["obstacle"]
    at: float = Field(ge=0, allow_inf_nan=False)
    shape: ShapeSpec


EventSpec = Annotated[FailEvent | ObstacleEvent, Field(discriminator="type")]


class SimParams(_Model):
    """How the simulation runs (all optional; times in simulated seconds).

    Parameters
    ----------
    dt
        Period of the local navigators (and of the vehicle integration and perception).
    path_period
        Period of the path planners (map repair, votes).
    mission_period
        Period of the mission planner (replanning with the current costs).
    map_resolution
        Side of a cell of the shared map the path planners plan on (a multiple of the world's
        resolution: the resolution reduction).
    caution
        Width of the caution zone around grown obstacles (metres), and ``caution_cost``, the
        cost of its cells (:func:`grammps.paths.processing.add_caution`).
    plan_time_limit
        Seconds of wall time for one mission plan: a safety cap. The mission planner's
        heuristics stop on their own when they stop improving (deterministic for a seed), so
        the same scenario and seed give the same run unless a plan hits this limit.
    max_time
        The run stops at this simulated time even if the mission is not done.
    goal_tolerance
        Default distance at which a goal counts as reached.
    safety_gap
        The smallest allowed gap between two robots' bodies (checked, and reported).
    stop_distance
        Centre distance below which a lower-priority robot stops for a moving higher-priority
        one (default: the larger sensor range plus a vehicle length).
    frame_period
        Simulated seconds between recorded animation frames.
    """

    dt: float = Field(0.2, gt=0, le=5, allow_inf_nan=False)
    path_period: float = Field(0.6, gt=0, allow_inf_nan=False)
    mission_period: float = Field(5.0, gt=0, allow_inf_nan=False)
    map_resolution: float = Field(0.5, gt=0, allow_inf_nan=False)
    caution: float = Field(1.5, ge=0, allow_inf_nan=False)
    caution_cost: float = Field(3.0, ge=1, allow_inf_nan=False)
    plan_time_limit: float = Field(2.0, gt=0, allow_inf_nan=False)
    max_time: float = Field(1800.0, gt=0, allow_inf_nan=False)
    goal_tolerance: float = Field(1.5, gt=0, allow_inf_nan=False)
    safety_gap: float = Field(0.2, ge=0, allow_inf_nan=False)
    stop_distance: float | None = Field(None, gt=0, allow_inf_nan=False)
    frame_period: float = Field(2.0, gt=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _check(self) -> SimParams:
        if self.path_period < self.dt or self.mission_period < self.path_period:
            raise ValueError(
                "rates must be ordered: dt <= path_period <= mission_period "
                "(navigator fastest, mission planner slowest)"
            )
        return self


class SimScenario(Scenario):
    """A whole simulated mission (see the module docstring and ``docs/scenarios.md``)."""

    description: str | None = None
    seed: int = 0
    world: WorldSpec
    prior: PriorSpec | Literal["none", "world"] = "none"
    robots: list[SimRobotSpec] = Field(min_length=1)  # type: ignore[assignment]
    goals: list[SimGoalSpec] = Field(default_factory=list)  # type: ignore[assignment]
    events: list[EventSpec] = Field(default_factory=list)
    sim: SimParams = Field(default_factory=lambda: SimParams.model_validate({}))
    #: the folder of the scenario file (map files are relative to it); set by :meth:`load`
    base_dir: str | None = None

    @model_validator(mode="after")
    def _check_sim(self) -> SimScenario:
        robots, goals = set(self.robot_names), set(self.goal_names)
        for i, ev in enumerate(self.events):
            if isinstance(ev, FailEvent):
                if ev.robot not in robots:
                    raise ValueError(f"events.{i}: unknown robot {ev.robot!r}")
                if ev.on_goal is not None and ev.on_goal not in goals:
                    raise ValueError(f"events.{i}: unknown goal {ev.on_goal!r}")
        if self.mission is None:
            raise ValueError("a simulation scenario needs a 'mission'")
        ratio = self.sim.map_resolution / self.world.resolution
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(
                f"sim.map_resolution ({self.sim.map_resolution}) must be a whole multiple of "
                f"world.resolution ({self.world.resolution})"
            )
        if self.world.size is not None:
            (ox, oy), (w, h) = self.world.origin, self.world.size
            places = [("robots", i, r.name, r.position) for i, r in enumerate(self.robots)]
            places += [("goals", i, g.name, g.position) for i, g in enumerate(self.goals)]
            for kind, i, name, (x, y) in places:
                if not (ox < x < ox + w and oy < y < oy + h):
                    raise ValueError(f"{kind}.{i} ({name}) is outside the world")
        return self

    @property
    def prior_spec(self) -> PriorSpec:
        """The prior as a :class:`PriorSpec`."""
        if isinstance(self.prior, PriorSpec):
            return self.prior
        return PriorSpec(known=self.prior)

    def with_seed(self, seed: int) -> SimScenario:
        """The same scenario with another seed."""
        return self.model_copy(update={"seed": int(seed)})

    def with_sim(self, **changes: float) -> SimScenario:
        """The same scenario with some :class:`SimParams` changed (validated)."""
        params = SimParams.model_validate({**self.sim.model_dump(), **changes})
        return self.model_copy(update={"sim": params})

    def resolve(self, file: str) -> Path:
        """A path named in the scenario, relative to the scenario file's folder."""
        p = Path(file)
        if not p.is_absolute() and self.base_dir is not None:
            p = Path(self.base_dir) / p
        return p

    @classmethod
    def load(cls, path: str | Path) -> SimScenario:
        """Read and validate a simulation scenario; :class:`InputError` naming file and field."""
        data = load_yaml(path)
        data["base_dir"] = str(Path(path).resolve().parent)
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(format_validation_error(exc, str(path))) from None


def _scenario_dir() -> Path:
    return Path(str(resources.files("grammps.sim") / "scenarios"))


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios shipped in the package: name (file stem) -> path."""
    return {p.stem: p for p in sorted(_scenario_dir().glob("*.yaml"))}


def resolve_scenario(name_or_path: str) -> Path:
    """A scenario file path from a path or the name of a shipped scenario."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml", ".json") or p.is_file():
        if not p.is_file():
            raise InputError(f"no scenario file {name_or_path!r}")
        return p
    shipped = shipped_scenarios()
    if name_or_path in shipped:
        return shipped[name_or_path]
    names = ", ".join(shipped) or "(none)"
    raise InputError(
        f"{name_or_path!r} is neither a scenario file nor a shipped scenario (shipped: {names})"
    )
