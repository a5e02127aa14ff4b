"""What a run produces: the summary (the interfaces spec's run summary JSON), the event log, and
the record the figures are drawn from. Plain data; no plotting here."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Frame", "RobotRecord", "RunResult", "WorldRecord"]

FArr = npt.NDArray[np.float64]
BArr = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class RobotRecord:
    """A robot as the figures draw it."""

    name: str
    kind: str
    width: float
    length: float
    sensor_range: float
    sensor_fov: float


@dataclass(frozen=True)
class WorldRecord:
    """The true world and the map the robots built, for drawing.

    ``truth`` is the fine raster (``True`` = obstacle); ``polygons`` the outlines of the shapes;
    ``known`` the shared map's raw obstacle cells at ``map_resolution`` (what the robots
    told each other, prior included); ``discovered`` the true obstacle cells of the fine raster
    that some robot has seen; ``prior`` the shared cells known at the start.
    """

    truth: BArr
    origin: tuple[float, float]
    resolution: float
    polygons: list[list[tuple[float, float]]]
    known: BArr
    discovered: BArr
    prior: BArr
    map_resolution: float

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the world."""
        rows, cols = self.truth.shape
        ox, oy = self.origin
        return (ox, ox + cols * self.resolution, oy, oy + rows * self.resolution)


@dataclass(frozen=True)
class Frame:
    """A snapshot for the animation (``known``: the discovered obstacles, fine raster)."""

    time: float
    poses: dict[str, tuple[float, float, float]]
    states: dict[str, str]
    routes: dict[str, list[str]]
    known: BArr
    reached: frozenset[str]
    paths: dict[str, list[tuple[float, float]]] = field(default_factory=dict)


@dataclass
class RunResult:
    """Everything a run leaves behind.

    ``summary`` is the run summary JSON of the interfaces spec (plus a few fields);
    ``events`` the event log (one JSON object per event, ``events.jsonl``); ``tracks`` each
    robot's driven path ``(t, x, y, heading)``; ``paths`` the robots' current paths to their
    next goals at the end; ``timing`` wall seconds per part.
    """

    scenario: str
    description: str
    summary: dict[str, Any]
    events: list[dict[str, Any]]
    robots: list[RobotRecord]
    goals: dict[str, tuple[float, float]]
    world: WorldRecord
    tracks: dict[str, FArr]
    routes: dict[str, list[str]]
    paths: dict[str, list[tuple[float, float]]]
    final_poses: dict[str, tuple[float, float, float]]
    states: dict[str, str]
    frames: list[Frame] = field(default_factory=list)
    timing: dict[str, float] = field(default_factory=dict)
    sim_time: float = 0.0
    wall_time: float = 0.0

    @property
    def completed(self) -> bool:
        """Whether the whole mission was done."""
        return bool(self.summary.get("completed"))
