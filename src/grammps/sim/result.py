"""What a run produces: the summary (the run summary JSON of docs/interfaces.md), the event
log, and the record the figures are drawn from. Plain data; no plotting here."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Frame", "GoalVisit", "RobotRecord", "RunResult", "RunSummary", "WorldRecord"]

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
class GoalVisit:
    """A goal reached: which, by whom, at what simulated time (seconds)."""

    goal: str
    robot: str
    time: float

    def to_dict(self) -> dict[str, Any]:
        """``{"goal": ..., "robot": ..., "time": ...}``, as in the run summary JSON."""
        return {"goal": self.goal, "robot": self.robot, "time": self.time}


_LISTS = ("failed_robots", "unreachable")


@dataclass(frozen=True, eq=False)
class RunSummary(Mapping[str, Any]):
    """The run summary: what ``grammps run --json`` prints and ``summary.json`` holds.

    Read it by attribute (``summary.completed``, ``summary.mission_time``) or, as the JSON
    object it is written as, by key (``summary["goals_reached"]`` gives the JSON form: a list
    of ``{"goal", "robot", "time"}`` objects); :meth:`to_dict` gives that whole object and
    :meth:`from_dict` reads one back. Fields beyond these (from a newer writer) are kept in
    ``extra`` and written back after them. Two summaries, or a summary and a JSON object, are
    equal when their JSON objects are.

    >>> s = RunSummary.from_dict({"scenario": "demo", "completed": True, "mission_time": 12.5,
    ...                           "goals_reached": [{"goal": "G1", "robot": "R1", "time": 4.0}]})
    >>> s.completed, s.goals_reached[0].robot, s["goals_reached"][0]["time"]
    (True, 'R1', 4.0)
    >>> RunSummary.from_dict(s.to_dict()) == s
    True
    """

    scenario: str
    completed: bool
    mission_time: float = 0.0
    goals_reached: tuple[GoalVisit, ...] = ()
    distance: Mapping[str, float] = field(default_factory=dict)
    failed_robots: tuple[str, ...] = ()
    unreachable: tuple[str, ...] = ()
    replans: int = 0
    mission: str = ""
    metric: str = ""
    seed: int | None = None
    sim_time: float = 0.0
    wall_time: float = 0.0
    collisions: int = 0
    too_close: int = 0
    min_gap: float | None = None
    event_counts: Mapping[str, int] = field(default_factory=dict)
    amendments: tuple[Mapping[str, Any], ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSummary:
        """Read a run summary JSON object (missing fields take their defaults)."""
        names = {f.name for f in fields(cls)} - {"extra"}
        kw: dict[str, Any] = {k: v for k, v in data.items() if k in names}
        kw["goals_reached"] = tuple(
            g if isinstance(g, GoalVisit) else GoalVisit(str(g["goal"]), str(g["robot"]), g["time"])
            for g in data.get("goals_reached", ())
        )
        for k in _LISTS:
            kw[k] = tuple(str(x) for x in data.get(k, ()))
        for k in ("distance", "event_counts"):
            kw[k] = dict(data.get(k, {}))
        kw["amendments"] = tuple(dict(a) for a in data.get("amendments", ()))
        extra = {k: v for k, v in data.items() if k not in names}
        return cls(**kw, extra=extra)

    def to_dict(self) -> dict[str, Any]:
        """The run summary JSON object (plain lists, dicts, numbers and strings)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "extra":
                continue
            v = getattr(self, f.name)
            if f.name == "goals_reached":
                v = [g.to_dict() for g in v]
            elif f.name in _LISTS:
                v = list(v)
            elif f.name == "amendments":
                v = [dict(a) for a in v]
            elif isinstance(v, Mapping):
                v = dict(v)
            out[f.name] = v
        out.update(self.extra)
        return out

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())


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

    ``summary`` is the run summary (:class:`RunSummary`);
    ``events`` the event log (one JSON object per event, ``events.jsonl``); ``tracks`` each
    robot's driven path ``(t, x, y, heading)``; ``paths`` the robots' current paths to their
    next goals at the end; ``timing`` wall seconds per part.
    """

    scenario: str
    description: str
    summary: RunSummary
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
        return self.summary.completed
