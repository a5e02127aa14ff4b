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

Errors name the file and the field (``robots.0.kind: Input should be 'car' or 'omni'``); a
field the scenario does not know is refused with the nearest known name. Everything is checked
here, once: every number is finite and bounded, what a run allocates is bounded (the world's
raster, :data:`MAX_WORLD_CELLS`; the shared map, :data:`MAX_MAP_CELLS`; all its grids,
:data:`MAX_MEMORY`), no robot moves more than :data:`STEP_FRACTION` of its body in one time
step, no robot starts inside an obstacle and no goal lies inside one the robots know. A
sensor's range is clipped to the world's diagonal.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BeforeValidator,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from grammps.errors import InputError
from grammps.mission.ast import robots_of as ast_robots_of
from grammps.mission.parser import parse_mission
from grammps.scenario import (
    MAX_LENGTH,
    WHOLE,
    Coord,
    GoalSpec,
    Length,
    RobotSpec,
    Scenario,
    Seed,
    StrictModel,
    Vec2,
    bounded,
    check_seed,
    format_validation_error,
    load_yaml,
)

__all__ = [
    "MAX_AXIS_CELLS",
    "MAX_CLUTTER_CHECKS",
    "MAX_GROWTH_CELLS",
    "MAX_MAP_CELLS",
    "MAX_MEMORY",
    "MAX_SHAPE_WORK",
    "MAX_STEPS",
    "MAX_WORLD_CELLS",
    "STEP_FRACTION",
    "CircleSpec",
    "ClutterSpec",
    "FailEvent",
    "MapFileSpec",
    "NavigatorName",
    "ObstacleEvent",
    "PartsSpec",
    "PathPlannerName",
    "PolygonSpec",
    "PriorSpec",
    "RectSpec",
    "SensorSpec",
    "ShapeSpec",
    "SimGoalSpec",
    "SimParams",
    "SimRobotSpec",
    "SimScenario",
    "TransportName",
    "WorldSpec",
    "is_simulation_data",
    "resolve_scenario",
    "shipped_scenarios",
]

# -- limits ------------------------------------------------------------------------------------

#: most cells of the world's raster (``size / world.resolution``, both axes multiplied)
MAX_WORLD_CELLS = 20_000_000
#: most cells of the raster along one axis
MAX_AXIS_CELLS = 100_000
#: most cells of the shared map the path planners plan on (``size / sim.map_resolution``)
MAX_MAP_CELLS = 4_000_000
#: most bytes of grids a run keeps (an estimate: rasters per robot and per animation frame,
#: one path planner per goal on the shared map)
MAX_MEMORY = 2 * 2**30
#: most raster-cell visits to draw the obstacles (shapes, clutter, events, prior shapes); a
#: polygon's cells count once per vertex, four times (they cost more than a copy): about 3 s
MAX_SHAPE_WORK = 5e9
#: most distance checks to place the clutter clear of the robots and goals (50 tries a rock)
MAX_CLUTTER_CHECKS = 50_000_000
#: most simulation steps (``sim.max_time / sim.dt``)
MAX_STEPS = 1_000_000
#: widest obstacle growth (half the widest body, or the caution zone) in shared-map cells
MAX_GROWTH_CELLS = 64
#: a robot moves at most this fraction of its body's smaller side in one time step ``sim.dt``
STEP_FRACTION = 0.5
#: most points of a polygon
MAX_POLYGON_POINTS = 10_000
#: latest simulated time (seconds) of ``sim.max_time`` and the periods
MAX_SIM_TIME = 1e6
#: latest time of an event (seconds)
MAX_EVENT_TIME = 1e7

#: work counted for each obstacle whatever its size (its outline, its checks: Python's share)
_SHAPE_OVERHEAD = 1e5
#: bytes a path planner (D* Lite) keeps per shared-map cell, and per cell of a robot's rasters
_PLANNER_BYTES = 56
_ROBOT_FINE_BYTES = 2
_ROBOT_COARSE_BYTES = 17

Angle = Annotated[float, bounded(-1e6, 1e6, unit="degrees")]
#: the largest declared ``compute`` capacity of a robot
MAX_COMPUTE = 1e6
Time = Annotated[float, bounded(0.0, MAX_EVENT_TIME, unit="s")]
Period = Annotated[float, bounded(0.0, MAX_SIM_TIME, lo_open=True, unit="s")]
Gap = Annotated[float, bounded(0.0, MAX_LENGTH, unit="m")]


def _even_odd(px: np.ndarray, py: np.ndarray, pts: list[Vec2]) -> np.ndarray:
    """Points inside a polygon by the even-odd rule (the rule the world's raster uses)."""
    inside = np.zeros(px.shape, dtype=bool)
    n = len(pts)
    for i in range(n):
        x1, y1 = pts[i]
        x2, y2 = pts[(i + 1) % n]
        if y1 == y2:
            continue
        crosses = (py >= min(y1, y2)) & (py < max(y1, y2))
        xint = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (px < xint)
    return inside


class CircleSpec(StrictModel):
    """A disc: ``{type: circle, center: [x, y], radius: r}``."""

    type: Literal["circle"]
    center: Vec2
    radius: Length

    def bbox(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)``."""
        (cx, cy), r = self.center, self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def contains(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Which points lie in the disc (its edge included)."""
        (cx, cy), r = self.center, self.radius
        out: np.ndarray = (px - cx) ** 2 + (py - cy) ** 2 <= r * r
        return out


class RectSpec(StrictModel):
    """A rectangle: ``{type: rect, center: [x, y], size: [w, h], angle: deg}`` (angle 0)."""

    type: Literal["rect"]
    center: Vec2
    size: tuple[Length, Length]
    angle: Angle = 0.0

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

    def bbox(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)``."""
        pts = self.corners()
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        return (min(xs), min(ys), max(xs), max(ys))

    def contains(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Which points lie in the rectangle (its edge included)."""
        a = math.radians(self.angle)
        dx, dy = px - self.center[0], py - self.center[1]
        u = math.cos(a) * dx + math.sin(a) * dy
        v = -math.sin(a) * dx + math.cos(a) * dy
        out: np.ndarray = (np.abs(u) <= self.size[0] / 2) & (np.abs(v) <= self.size[1] / 2)
        return out


class PolygonSpec(StrictModel):
    """A simple polygon: ``{type: polygon, points: [[x, y], ...]}`` (3 to 10,000 points)."""

    type: Literal["polygon"]
    points: list[Vec2] = Field(min_length=3, max_length=MAX_POLYGON_POINTS)

    def bbox(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)``."""
        xs, ys = [p[0] for p in self.points], [p[1] for p in self.points]
        return (min(xs), min(ys), max(xs), max(ys))

    def contains(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Which points lie in the polygon (even-odd rule)."""
        return _even_odd(px, py, self.points)


#: an obstacle shape, told apart by its ``type``
ShapeSpec = Annotated[CircleSpec | RectSpec | PolygonSpec, Field(discriminator="type")]
_Shape = CircleSpec | RectSpec | PolygonSpec

_IMAGE_SUFFIXES = (".png", ".bmp", ".gif", ".jpg", ".jpeg", ".pgm", ".pbm")


class MapFileSpec(StrictModel):
    """A grid map file: a Moving AI ``.map`` or an occupancy image (``.png``, dark = obstacle).

    ``file`` is relative to the scenario file; ``resolution`` is the side of one map cell (or
    pixel) in metres; ``origin`` the world point of the map's low corner.
    """

    file: str = Field(min_length=1)
    resolution: Annotated[float, bounded(1e-3, 1e4, unit="m")] = 1.0
    origin: Vec2 = (0.0, 0.0)

    @field_validator("file")
    @classmethod
    def _suffix(cls, v: str) -> str:
        if Path(v).suffix.lower() not in (".map", *_IMAGE_SUFFIXES):
            raise ValueError(f"{v!r}: a map file must be a Moving AI .map or an image (.png)")
        return v


def _map_shape(path: Path) -> tuple[int, int]:
    """``(rows, cols)`` of a map file from its header alone; ``ValueError`` if unreadable."""
    if path.suffix.lower() == ".map":
        try:
            with path.open("rb") as fh:
                head = fh.read(4096).decode("ascii", errors="replace")
        except OSError as exc:
            raise ValueError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
        fields: dict[str, str] = {}
        for line in head.splitlines():
            parts = line.split()
            if len(parts) == 1 and parts[0].lower() == "map":
                break
            if len(parts) == 2:
                fields[parts[0].lower()] = parts[1]
        try:
            rows, cols = int(fields["height"]), int(fields["width"])
        except (KeyError, ValueError):
            raise ValueError(
                f"{str(path)!r}: not a Moving AI map (no integer 'height' and 'width')"
            ) from None
    else:
        from PIL import Image, UnidentifiedImageError

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                with Image.open(path) as img:
                    cols, rows = img.size
        except Image.DecompressionBombError as exc:
            raise ValueError(f"{str(path)!r}: image too large ({exc})") from None
        except (OSError, UnidentifiedImageError, ValueError) as exc:
            raise ValueError(f"cannot read the image {str(path)!r}: {exc}") from None
    if rows < 1 or cols < 1:
        raise ValueError(f"{str(path)!r}: the map has no cells ({rows} x {cols})")
    if rows * cols > MAX_WORLD_CELLS or max(rows, cols) > MAX_AXIS_CELLS:
        raise ValueError(
            f"{str(path)!r}: the map has {rows} x {cols} cells; at most {MAX_WORLD_CELLS:,} "
            f"cells and {MAX_AXIS_CELLS:,} along a side are read"
        )
    return rows, cols


class ClutterSpec(StrictModel):
    """Random rocks: ``count`` polygons with radii drawn from ``radius``, from ``seed``.

    Rocks keep ``clearance`` metres free around every robot's start and every goal; ``region``
    ``[x_min, y_min, x_max, y_max]`` bounds them (default: the whole world less a 1 m border).
    Without ``seed`` the scenario's ``seed`` is used (so ``grammps run --seed N`` reshuffles).
    """

    count: Annotated[int, WHOLE, Field(ge=0, le=10000)]
    radius: tuple[Length, Length] = (0.5, 1.5)
    clearance: Gap = 3.0
    region: tuple[Coord, Coord, Coord, Coord] | None = None
    seed: Seed | None = None

    @model_validator(mode="after")
    def _check(self) -> ClutterSpec:
        if self.radius[0] > self.radius[1]:
            raise ValueError("radius must be [min, max] with min <= max")
        if self.region is not None:
            x0, y0, x1, y1 = self.region
            if not (x0 < x1 and y0 < y1):
                raise ValueError("region must be [x_min, y_min, x_max, y_max] with min < max")
        return self


class WorldSpec(StrictModel):
    """The true world, which the robots only learn by looking.

    ``size`` ``[width, height]`` (metres, from ``origin``) may be left out when a ``map`` file
    gives it. ``resolution`` is the cell of the simulator's raster of the truth (what the
    sensors ray-cast and collisions are checked on). ``obstacles``, ``map`` and ``clutter`` add
    up. The border of the world is a wall.
    """

    size: tuple[Length, Length] | None = None
    origin: Vec2 = (0.0, 0.0)
    resolution: Annotated[float, bounded(1e-3, 10.0, unit="m")] = 0.25
    obstacles: list[ShapeSpec] = Field(default_factory=list)
    map: MapFileSpec | None = None
    clutter: ClutterSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> WorldSpec:
        if self.size is None and self.map is None:
            raise ValueError("the world needs a 'size' [width, height] or a 'map' file")
        return self


def _prior_word(v: Any) -> Any:
    # ``prior: none`` / ``prior: world`` is short for ``prior: {known: none}`` / ``{known: world}``
    return {"known": v} if isinstance(v, str) else v


class PriorSpec(StrictModel):
    """What the robots know at the start.

    ``known: none`` (the default: an empty world is assumed), ``known: world`` (the whole
    truth), or ``known: shapes`` with ``obstacles`` listing the known ones (same shapes as the
    world's) and/or a ``map`` file. ``prior: none`` and ``prior: world`` are short forms.
    """

    known: Literal["none", "world", "shapes"] = "none"
    obstacles: list[ShapeSpec] = Field(default_factory=list)
    map: MapFileSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> PriorSpec:
        if self.known != "shapes" and (self.obstacles or self.map is not None):
            raise ValueError("prior obstacles or map need 'known: shapes'")
        return self


class SensorSpec(StrictModel):
    """A range sensor: ``range`` metres and field of view ``fov`` degrees (centred ahead).

    Defaults follow the paper: 2 vehicle lengths, 120 degrees for cars, 360 for omni robots.
    A range beyond the world's diagonal is clipped to it (:class:`SimScenario`).
    """

    range: Length | None = None
    fov: Annotated[float, bounded(0.0, 360.0, lo_open=True, unit="degrees")] | None = None


class SimRobotSpec(RobotSpec):
    """A simulated robot: a base robot (name, position, speed) with a body and a sensor."""

    kind: Literal["car", "omni"] = "car"
    heading: Angle = 0.0
    width: Length | None = None
    length: Length | None = None
    min_turn_radius: Length | None = None
    sensor: SensorSpec = Field(default_factory=lambda: SensorSpec.model_validate({}))
    priority: Annotated[int, WHOLE, Field(ge=-(10**9), le=10**9)] | None = None
    #: path-planning capacity: goals' path planners are placed on robots in proportion to it
    compute: Annotated[float, bounded(0.0, MAX_COMPUTE, lo_open=True)] = 1.0

    @property
    def body(self) -> tuple[float, float]:
        """``(width, length)``: cars 2 x 4 m, omni robots 0.8 x 0.8 m unless given."""
        if self.kind == "car":
            return (self.width or 2.0, self.length or 4.0)
        return (self.width or 0.8, self.length or 0.8)

    @property
    def turn_radius(self) -> float:
        """Minimum turning radius (cars: default 1.25 vehicle lengths; omni: 0)."""
        if self.kind == "omni":
            return 0.0
        return self.min_turn_radius or 1.25 * self.body[1]

    @property
    def sensor_range(self) -> float:
        """The sensor's range (default 2 vehicle lengths; omni robots at least 4 m).

        In a :class:`SimScenario` it is at most the world's diagonal.
        """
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

    @property
    def max_step(self) -> float:
        """The farthest it may move in one time step: :data:`STEP_FRACTION` of its smaller side."""
        return STEP_FRACTION * min(self.body)


class SimGoalSpec(GoalSpec):
    """A goal, reached when a robot's centre comes within ``tolerance`` metres."""

    tolerance: Length | None = None


class FailEvent(StrictModel):
    """A robot fails: ``{type: fail, robot: R1, at: 120}`` or ``{..., on_goal: G3}``.

    With ``on_goal`` the robot fails right after reaching that goal (the visit counts).
    """

    type: Literal["fail"]
    robot: str
    at: Time | None = None
    on_goal: str | None = None

    @model_validator(mode="after")
    def _check(self) -> FailEvent:
        if (self.at is None) == (self.on_goal is None):
            raise ValueError("a fail event needs exactly one of 'at' (a time) and 'on_goal'")
        return self


class ObstacleEvent(StrictModel):
    """An obstacle appears in the true world at time ``at``: ``{type: obstacle, at, shape}``."""

    type: Literal["obstacle"]
    at: Time
    shape: ShapeSpec


EventSpec = Annotated[FailEvent | ObstacleEvent, Field(discriminator="type")]


class SimParams(StrictModel):
    """How the simulation runs (all optional; times in simulated seconds).

    Parameters
    ----------
    dt
        Period of the local navigators (and of the vehicle integration and perception); at
        most 5 s, and short enough that no robot moves more than :data:`STEP_FRACTION` of its
        body's smaller side in one step (checked by :class:`SimScenario`).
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
        The run stops at this simulated time even if the mission is not done (at most
        :data:`MAX_STEPS` steps of ``dt``).
    goal_tolerance
        Default distance at which a goal counts as reached.
    safety_gap
        The smallest allowed gap between two robots' bodies (checked, and reported).
    stop_distance
        Centre distance below which a lower-priority robot stops for a moving higher-priority
        one (default: the larger sensor range plus a vehicle length).
    frame_period
        Simulated seconds between recorded animation frames.
    hysteresis_rel, hysteresis_abs
        Plan adoption hysteresis (:class:`~grammps.sim.base.BaseStation`): a new plan that
        trades or reorders the goals of the routes being driven, while those routes are still
        valid, is adopted only when its cost (the mission's metric) is lower than the cost of
        keeping them by more than ``max(hysteresis_rel * kept cost, hysteresis_abs)``;
        ``hysteresis_abs`` is in cost units (seconds for ``minmax``). Both 0: every plan is
        adopted (no hysteresis).
    """

    dt: Annotated[float, bounded(0.0, 5.0, lo_open=True, unit="s")] = 0.2
    path_period: Period = 0.6
    mission_period: Period = 5.0
    map_resolution: Annotated[float, bounded(1e-3, 1e3, unit="m")] = 0.5
    caution: Gap = 1.5
    caution_cost: Annotated[float, bounded(1.0, 1e6)] = 3.0
    plan_time_limit: Annotated[float, bounded(0.0, 3600.0, lo_open=True, unit="s")] = 2.0
    max_time: Period = 1800.0
    goal_tolerance: Length = 1.5
    safety_gap: Gap = 0.2
    stop_distance: Length | None = None
    frame_period: Period = 2.0
    hysteresis_rel: Annotated[float, bounded(0.0, 1.0)] = 0.02
    hysteresis_abs: Annotated[float, bounded(0.0, 1e6)] = 0.5

    @model_validator(mode="after")
    def _check(self) -> SimParams:
        if self.path_period < self.dt or self.mission_period < self.path_period:
            raise ValueError(
                "rates must be ordered: dt <= path_period <= mission_period "
                "(navigator fastest, mission planner slowest)"
            )
        steps = self.max_time / self.dt
        if steps > MAX_STEPS:
            raise ValueError(
                f"max_time / dt = {steps:.3g} steps; at most {MAX_STEPS:,} are run "
                "(a shorter max_time or a longer dt)"
            )
        return self


#: the built-in path planners a scenario may name (:data:`grammps.sim.parts.PATH_PLANNERS`)
PathPlannerName = Literal["dstar", "dijkstra"]
#: the built-in local navigators (:data:`grammps.sim.parts.NAVIGATORS`)
NavigatorName = Literal["arc"]
#: the built-in transports (:data:`grammps.sim.parts.TRANSPORTS`)
TransportName = Literal["in-process", "serialized"]


class PartsSpec(StrictModel):
    """Which built-in implementation of each replaceable part a run uses (by name only: a
    scenario never names code to import; Python callers pass their own to the simulation).

    Parameters
    ----------
    path_planner
        ``dstar`` (default): one D* Lite per goal, repaired after each map change;
        ``dijkstra``: one cost field per goal recomputed from scratch after each change (a
        baseline; slower on large maps, the same costs).
    navigator
        ``arc`` (default): :class:`~grammps.sim.navigator.ArcNavigator`.
    transport
        ``in-process`` (default); ``serialized``: in process, every message through JSON text
        as a network would carry it.

    The vehicle is each robot's ``kind`` (``car`` or ``omni``).
    """

    path_planner: PathPlannerName = "dstar"
    navigator: NavigatorName = "arc"
    transport: TransportName = "in-process"


class _SimOnly(StrictModel):
    """Validates a :class:`SimParams` under its scenario field name (``sim.dt: ...``)."""

    sim: SimParams


class SimScenario(Scenario):
    """A whole simulated mission (see the module docstring and ``docs/scenarios.md``).

    Validation checks everything that does not need a run (see the module docstring); map
    files are opened to read their size, and a prior map file is read to check that no robot
    or goal lies on one of its obstacles. Sensor ranges are clipped to the world's diagonal.
    """

    seed: Seed = 0
    world: WorldSpec
    prior: Annotated[PriorSpec, BeforeValidator(_prior_word)] = Field(
        default_factory=lambda: PriorSpec.model_validate({})
    )
    robots: list[SimRobotSpec] = Field(min_length=1)  # type: ignore[assignment]
    goals: list[SimGoalSpec] = Field(default_factory=list)  # type: ignore[assignment]
    events: list[EventSpec] = Field(default_factory=list)
    sim: SimParams = Field(default_factory=lambda: SimParams.model_validate({}))
    parts: PartsSpec = Field(default_factory=lambda: PartsSpec.model_validate({}))
    #: the folder of the scenario file (map files are relative to it); set by :meth:`load`
    base_dir: str | None = None

    #: ``(x_min, y_min, width, height)`` of the world, set by validation
    _extent: tuple[float, float, float, float] = PrivateAttr((0.0, 0.0, 1.0, 1.0))

    @model_validator(mode="after")
    def _check_sim(self) -> SimScenario:
        problems = self._names_problems()
        if self.mission is None:
            problems.append("a simulation scenario needs a 'mission'")
        try:
            self._extent = self._world_extent()
        except ValueError as exc:
            problems.append(str(exc))
            raise ValueError("\n".join(problems)) from None
        geometry = self._geometry_problems()
        problems += geometry
        problems += self._clutter_problems()
        problems += self._overlap_problems()
        if not geometry or not geometry[0].startswith("world.resolution:"):
            problems += _params_problems(self, self.sim)
        if not problems:
            problems += self._prior_map_problems()
        if problems:
            raise ValueError("\n".join(problems))
        return self._clip_sensors()

    # -- the checks ----------------------------------------------------------------------------

    def _names_problems(self) -> list[str]:
        robots, goals = set(self.robot_names), set(self.goal_names)
        out = []
        for i, ev in enumerate(self.events):
            if isinstance(ev, FailEvent):
                if ev.robot not in robots:
                    out.append(f"events.{i}.robot: unknown robot {ev.robot!r}")
                if ev.on_goal is not None and ev.on_goal not in goals:
                    out.append(f"events.{i}.on_goal: unknown goal {ev.on_goal!r}")
        return out + self._amendment_run_problems()

    def _amendment_run_problems(self) -> list[str]:
        """An amendment after ``sim.max_time`` (it would never apply), or naming a robot failed
        by then (a ``fail`` event ``at`` a time not after it: refused, as at run time)."""
        fails = [
            (ev.at, ev.robot)
            for ev in self.events
            if isinstance(ev, FailEvent) and ev.at is not None
        ]
        out = []
        for i, a in enumerate(self.amendments):
            if a.time > self.sim.max_time:
                out.append(
                    f"amendments.{i}.time: {a.time:g} s is after sim.max_time "
                    f"({self.sim.max_time:g} s), when the run ends: it would never apply"
                )
            gone = {r for at, r in fails if at <= a.time}
            if not gone:
                continue
            try:
                named = set(ast_robots_of(parse_mission(a.mission)))
            except InputError:
                continue  # reported by the scenario's own check
            for r in sorted(named & gone):
                out.append(
                    f"amendments.{i}.mission: names robot {r!r}, failed by then (a fail event "
                    f"at or before t = {a.time:g} s)"
                )
        return out

    def _world_extent(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, width, height)``: the world's size, or its map file's.

        The world's map file is opened (its header read, its size bounded) in either case.
        """
        ws = self.world
        shape = None
        if ws.map is not None:
            try:
                shape = _map_shape(self.resolve(ws.map.file))
            except ValueError as exc:
                raise ValueError(f"world.map.file: {exc}") from None
        if ws.size is not None:
            return (ws.origin[0], ws.origin[1], ws.size[0], ws.size[1])
        assert ws.map is not None and shape is not None
        rows, cols = shape
        ox, oy = ws.map.origin
        return (ox, oy, cols * ws.map.resolution, rows * ws.map.resolution)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the world (from ``size`` or its map file)."""
        ox, oy, w, h = self._extent
        return (ox, ox + w, oy, oy + h)

    @property
    def raster_shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the world's raster (as :func:`grammps.sim.world.build_world`)."""
        _, _, w, h = self._extent
        res = self.world.resolution
        return (max(1, round(h / res)), max(1, round(w / res)))

    @property
    def diagonal(self) -> float:
        """The length of the world's diagonal (the longest a sensor's range is)."""
        return math.hypot(self._extent[2], self._extent[3])

    def _geometry_problems(self) -> list[str]:
        out: list[str] = []
        ox, oy, w, h = self._extent
        rows, cols = self.raster_shape
        res = self.world.resolution
        if max(rows, cols) > MAX_AXIS_CELLS or rows * cols > MAX_WORLD_CELLS:
            out.append(
                f"world.resolution: a {_m(w)} x {_m(h)} m world at {res:g} m cells needs "
                f"{cols:,} x {rows:,} = {rows * cols:,} raster cells; the limit is "
                f"{MAX_WORLD_CELLS:,} cells ({MAX_AXIS_CELLS:,} along a side): use a coarser "
                "world.resolution or a smaller world"
            )
            return out  # the rest would be drawn on that raster
        places = [("robots", i, r.name, r.position) for i, r in enumerate(self.robots)]
        places += [("goals", i, g.name, g.position) for i, g in enumerate(self.goals)]
        places += [
            (f"amendments.{i}.goals", j, g.name, g.position)
            for i, a in enumerate(self.amendments)
            for j, g in enumerate(a.goals)
        ]
        for kind, i, name, (x, y) in places:
            if not (ox < x < ox + w and oy < y < oy + h):
                out.append(
                    f"{kind}.{i}.position: {kind}.{i} ({name}) at [{x:g}, {y:g}] is outside "
                    f"the world [{ox:g}, {ox + w:g}] x [{oy:g}, {oy + h:g}]"
                )
        for i, r in enumerate(self.robots):
            side = max(r.body)
            if side >= min(w, h):
                out.append(
                    f"robots.{i} ({r.name}): its body ({r.body[0]:g} x {r.body[1]:g} m) does "
                    f"not fit in the world ({_m(w)} x {_m(h)} m)"
                )
        out += self._inside_problems()
        out += self._shape_work_problems()
        return out

    def _inside_problems(self) -> list[str]:
        """Robot starts inside any obstacle shape; goals inside the shapes the robots know."""
        prior = self.prior
        true = [(f"world.obstacles.{j}", s) for j, s in enumerate(self.world.obstacles)]
        known = [(f"prior.obstacles.{j}", s) for j, s in enumerate(prior.obstacles)]
        if prior.known == "world":
            known = true + known
        out: list[str] = []
        places: list[tuple[str, str, list[SimRobotSpec] | list[SimGoalSpec], list[Any]]] = [
            ("robots", "starts inside", self.robots, true + known),
            ("goals", "lies inside", self.goals, known),
        ]
        places += [
            (f"amendments.{i}.goals", "lies inside", a.goals, known)  # type: ignore[misc]
            for i, a in enumerate(self.amendments)
        ]
        for kind, verb, items, shapes in places:
            if not items or not shapes:
                continue
            pts = np.array([it.position for it in items], dtype=np.float64)
            reported: set[tuple[int, str]] = set()
            for path, shape in shapes:
                x0, y0, x1, y1 = shape.bbox()
                near = np.flatnonzero(
                    (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
                )
                if near.size == 0:
                    continue
                hit = near[shape.contains(pts[near, 0], pts[near, 1])]
                for i in hit.tolist():
                    if (i, path) not in reported:
                        reported.add((i, path))
                        out.append(f"{kind}.{i} ({items[i].name}) {verb} {path}")
        return out

    def _overlap_problems(self) -> list[str]:
        """Robots whose bodies overlap at the start (they could never move apart safely)."""

        def corners(r: SimRobotSpec) -> list[tuple[float, float]]:
            w, length = r.body
            h = math.radians(r.heading)
            c, s = math.cos(h), math.sin(h)
            x, y = r.position
            return [
                (x + c * dx - s * dy, y + s * dx + c * dy)
                for dx, dy in (
                    (-length / 2, -w / 2),
                    (length / 2, -w / 2),
                    (length / 2, w / 2),
                    (-length / 2, w / 2),
                )
            ]

        def overlap(a: SimRobotSpec, b: SimRobotSpec) -> bool:
            pa, pb = corners(a), corners(b)
            for r in (a, b):  # separating axes: the edge normals of both rectangles
                h = math.radians(r.heading)
                for ax, ay in ((math.cos(h), math.sin(h)), (-math.sin(h), math.cos(h))):
                    ra = [px * ax + py * ay for px, py in pa]
                    rb = [px * ax + py * ay for px, py in pb]
                    if min(rb) >= max(ra) or min(ra) >= max(rb):
                        return False
            return True

        order = sorted(range(len(self.robots)), key=lambda i: self.robots[i].position[0])
        reach = [math.hypot(*self.robots[i].body) / 2 for i in range(len(self.robots))]
        widest = 2 * max(reach, default=0.0)
        out: list[str] = []
        for k, i in enumerate(order):  # a sweep along x: only neighbours within reach
            a = self.robots[i]
            for j in order[k + 1 :]:
                b = self.robots[j]
                if b.position[0] - a.position[0] > widest:
                    break
                if math.dist(a.position, b.position) >= reach[i] + reach[j]:
                    continue
                if overlap(a, b) and len(out) < 20:
                    first, second = sorted((i, j))
                    out.append(
                        f"robots.{second} ({self.robots[second].name}): its body overlaps "
                        f"robots.{first} ({self.robots[first].name})'s at the start"
                    )
        return out

    def _clutter_problems(self) -> list[str]:
        """Rocks must fit in the region they are drawn in (the world less a 1 m border)."""
        cl = self.world.clutter
        if cl is None:
            return []
        if cl.region is not None:
            x0, y0, x1, y1 = cl.region
            where = "world.clutter.region"
        else:
            ox, oy, w, h = self._extent
            x0, y0, x1, y1 = ox + 1, oy + 1, ox + w - 1, oy + h - 1
            where = "the world less a 1 m border"
        side = min(x1 - x0, y1 - y0)
        if not 2 * cl.radius[1] < side:
            return [
                f"world.clutter.radius: rocks up to {cl.radius[1]:g} m in radius do not fit in "
                f"{where} ({x1 - x0:g} x {y1 - y0:g} m): the largest radius must be less than "
                f"{max(side, 0) / 2:g} m"
            ]
        return []

    def _shape_work_problems(self) -> list[str]:
        """The obstacles must be drawable in reasonable time (:data:`MAX_SHAPE_WORK`)."""
        rows, cols = self.raster_shape
        cells = rows * cols
        res = self.world.resolution

        def draw(shape: _Shape) -> float:
            x0, y0, x1, y1 = shape.bbox()
            box = ((x1 - x0) / res + 2) * ((y1 - y0) / res + 2)
            vertices = len(shape.points) if isinstance(shape, PolygonSpec) else 4
            return 4 * vertices * min(box, cells) + _SHAPE_OVERHEAD

        # each obstacle added to the world is also compared with a copy of the raster
        added = [*self.world.obstacles]
        added += [e.shape for e in self.events if isinstance(e, ObstacleEvent)]
        work = sum(draw(s) + 3 * cells for s in added)
        work += sum(draw(s) for s in self.prior.obstacles)
        cl = self.world.clutter
        if cl is not None:
            rock = 4 * 10 * min((2 * cl.radius[1] / res + 2) ** 2, cells)
            work += cl.count * (rock + 3 * cells + _SHAPE_OVERHEAD)
        out = []
        if cl is not None:
            checks = 50 * cl.count * (len(self.robots) + len(self.goals))
            if checks > MAX_CLUTTER_CHECKS:
                out.append(
                    f"world.clutter.count: placing {cl.count:,} rocks clear of "
                    f"{len(self.robots) + len(self.goals):,} robots and goals may take "
                    f"{checks:,} distance checks; the limit is {MAX_CLUTTER_CHECKS:,}: fewer rocks"
                )
        if work > MAX_SHAPE_WORK:
            out.append(
                f"world: drawing the obstacles (shapes, clutter, obstacle events) on the "
                f"{cols:,} x {rows:,} raster takes about {work:.3g} cell visits; the limit is "
                f"{MAX_SHAPE_WORK:.3g}: fewer or smaller obstacles, or a coarser world.resolution"
            )
        return out

    def _prior_map_problems(self) -> list[str]:
        """Robots and goals on an obstacle of the prior map file (the file is read)."""
        spec = self.prior.map
        if spec is None:
            return []
        from grammps.paths.grid import GridMap

        path = self.resolve(spec.file)
        try:
            _map_shape(path)
            if path.suffix.lower() == ".map":
                grid = GridMap.from_movingai(path, resolution=spec.resolution)
                grid = GridMap(grid.costs, spec.origin, spec.resolution)
            else:
                grid = GridMap.from_png(path, resolution=spec.resolution, origin=spec.origin)
        except (ValueError, InputError) as exc:
            return [f"prior.map.file: {exc}"]
        out = []
        places: list[tuple[str, list[tuple[str, Vec2]]]] = [
            ("robots", [(r.name, r.position) for r in self.robots]),
            ("goals", [(g.name, g.position) for g in self.goals]),
        ]
        for kind, items in places:
            for i, (name, position) in enumerate(items):
                cell = grid.world_to_cell(position)
                if grid.in_bounds(cell) and not grid.traversable(cell):
                    verb = "starts" if kind == "robots" else "lies"
                    out.append(
                        f"{kind}.{i} ({name}) {verb} inside an obstacle of prior.map "
                        f"({spec.file}, cell row {cell[0]}, column {cell[1]})"
                    )
        return out

    def _clip_sensors(self) -> SimScenario:
        """The scenario with every sensor's range at most the world's diagonal."""
        diag = self.diagonal
        if all(r.sensor_range <= diag for r in self.robots):
            return self
        robots = [
            r
            if r.sensor_range <= diag
            else r.model_copy(update={"sensor": r.sensor.model_copy(update={"range": diag})})
            for r in self.robots
        ]
        out = self.model_copy(update={"robots": robots})
        out._extent = self._extent
        return out

    # -- access and variants -------------------------------------------------------------------

    @property
    def prior_spec(self) -> PriorSpec:
        """The prior as a :class:`PriorSpec`."""
        prior: Any = self.prior
        if isinstance(prior, str):  # put there by model_copy(update=...), which does not validate
            return PriorSpec.model_validate({"known": prior})
        assert isinstance(prior, PriorSpec)
        return prior

    def with_seed(self, seed: int) -> SimScenario:
        """The same scenario with another seed; :class:`InputError` for a bad one."""
        try:
            value = check_seed(seed)
        except ValueError as exc:
            raise InputError(f"{self.name}: seed: {exc}") from None
        return self.model_copy(update={"seed": value})

    def with_sim(self, **changes: float) -> SimScenario:
        """The same scenario with some :class:`SimParams` changed, validated as in a file.

        Raises :class:`InputError` naming the ``sim`` fields when the result is invalid (a
        ``dt`` too long for a robot, rates out of order, ...).
        """
        data = {"sim": {**self.sim.model_dump(), **changes}}
        try:
            params = _SimOnly.model_validate(data).sim
        except ValidationError as exc:
            raise InputError(format_validation_error(exc, self.name, data)) from None
        problems = _params_problems(self, params)
        if problems:
            n = len(problems)
            raise InputError(
                f"{self.name}: invalid scenario ({n} problem{'s' if n > 1 else ''}):\n"
                + "\n".join(f"  {p}" for p in problems)
            )
        out = self.model_copy(update={"sim": params})
        out._extent = self._extent
        return out

    def resolve(self, file: str) -> Path:
        """A path named in the scenario, relative to the scenario file's folder."""
        p = Path(file)
        if not p.is_absolute() and self.base_dir is not None:
            p = Path(self.base_dir) / p
        return p

    @classmethod
    def from_data(cls, data: Any, source: str, base_dir: str | None = None) -> SimScenario:
        """Validate a simulation scenario's data (map files relative to ``base_dir``)."""
        if base_dir is not None and isinstance(data, Mapping):
            data = {**data, "base_dir": base_dir}
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(format_validation_error(exc, source, data)) from None

    @classmethod
    def load(cls, path: str | Path) -> SimScenario:
        """Read and validate a simulation scenario; :class:`InputError` naming file and field."""
        return cls.from_data(load_yaml(path), str(path), str(Path(path).resolve().parent))


def _m(x: float) -> str:
    """Metres as people write them: ``60``, ``0.25``, ``1,000,000``, ``1.5e+20``."""
    if abs(x) < 1e15 and x == round(x):
        return f"{x:,.0f}"
    return f"{x:.6g}"


def _params_problems(sc: SimScenario, p: SimParams) -> list[str]:
    """What is wrong with running ``sc`` with the simulation parameters ``p``."""
    out: list[str] = []
    res = sc.world.resolution
    ratio = p.map_resolution / res
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        return [
            f"sim.map_resolution ({p.map_resolution:g}) must be a whole multiple of "
            f"world.resolution ({res:g})"
        ]
    rows, cols = sc.raster_shape
    f = round(ratio)
    crows, ccols = -(-rows // f), -(-cols // f)
    coarse = crows * ccols
    if coarse > MAX_MAP_CELLS:
        out.append(
            f"sim.map_resolution: the shared map at {p.map_resolution:g} m cells needs "
            f"{ccols:,} x {crows:,} = {coarse:,} cells; the limit is {MAX_MAP_CELLS:,}: use a "
            "coarser sim.map_resolution or a smaller world"
        )
    for i, r in enumerate(sc.robots):
        step = r.speed * p.dt
        if step > r.max_step * (1 + 1e-9):
            out.append(
                f"sim.dt: {p.dt:g} s is too long for robots.{i} ({r.name}): at {r.speed:g} m/s "
                f"it would move {step:.3g} m in one step, more than {STEP_FRACTION:g} of its "
                f"body's smaller side ({r.max_step:.3g} m); use sim.dt <= "
                f"{r.max_step / r.speed:.3g} or a lower speed"
            )
    grow = max(r.body[0] for r in sc.robots) / 2
    for what, metres in (("half the widest robot body", grow), ("sim.caution", p.caution)):
        k = metres / p.map_resolution
        if k > MAX_GROWTH_CELLS:
            out.append(
                f"sim.map_resolution: {what} ({metres:g} m) spans {k:.3g} shared-map cells; "
                f"obstacles are grown by at most {MAX_GROWTH_CELLS} cells: use a coarser "
                "sim.map_resolution"
            )
    frames = p.max_time / p.frame_period + 1
    fine = rows * cols
    n_robots, n_goals = len(sc.robots), max(1, len(sc.goals))
    memory = fine * (n_robots * _ROBOT_FINE_BYTES + frames + 4) + coarse * (
        n_goals * _PLANNER_BYTES + n_robots * _ROBOT_COARSE_BYTES + 40
    )
    if memory > MAX_MEMORY:
        robots_s = f"{n_robots} robot{'s' if n_robots > 1 else ''}"
        goals_s = f"{n_goals} goal{'s' if n_goals > 1 else ''}"
        out.append(
            f"the run would keep about {memory / 2**30:.3g} GiB of grids ({fine:,} raster cells "
            f"for {robots_s} and {frames:,.0f} animation frames, {coarse:,} shared-map cells for "
            f"the path planners of {goals_s}); the limit is {MAX_MEMORY / 2**30:g} GiB: use a "
            "coarser world.resolution or sim.map_resolution, a smaller world, or a longer "
            "sim.frame_period"
        )
    return out


def is_simulation_data(data: Mapping[str, Any]) -> bool:
    """Whether a scenario file's data is a simulation scenario (it has a simulation field).

    The fields only :class:`SimScenario` has are ``world``, ``prior``, ``events``, ``sim``,
    ``parts`` and ``seed``; a file with any of them is read as a simulation scenario, else as
    a base one.
    """
    own = set(SimScenario.model_fields) - set(Scenario.model_fields) - {"base_dir"}
    return any(k in own for k in data)


def _scenario_dir() -> Path:
    return Path(str(resources.files("grammps.sim") / "scenarios"))


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios shipped in the package: name (file stem) -> path."""
    return {p.stem: p for p in sorted(_scenario_dir().glob("*.yaml"))}


def resolve_scenario(name_or_path: str) -> Path:
    """A scenario file path from a path or the name of a shipped scenario."""
    p = Path(name_or_path)
    try:
        is_file = p.is_file()
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte
        reason = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"cannot read scenario file {name_or_path[:200]!r}: {reason}") from None
    if p.suffix in (".yaml", ".yml", ".json") or is_file:
        if not is_file:
            raise InputError(f"no scenario file {name_or_path[:200]!r}")
        return p
    shipped = shipped_scenarios()
    if name_or_path in shipped:
        return shipped[name_or_path]
    names = ", ".join(shipped) or "(none)"
    raise InputError(
        f"{name_or_path!r} is neither a scenario file nor a shipped scenario (shipped: {names})"
    )
