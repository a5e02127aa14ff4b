"""Scenario files: robots, goals, the mission, and where the costs come from.

The format is the interfaces spec's (YAML; JSON is valid YAML)::

    name: two-robots
    robots:
      - {name: R1, position: [2.0, 3.0], speed: 1.0}
      - {name: R2, position: [40.0, 3.0]}
    goals:
      - {name: G1, position: [10.0, 20.0]}
    mission: "(R1 | R2)(G1)"
    metric: minmax
    costs:                       # optional; then no geometry is used
      robot_to_goal: {R1: {G1: 12.5}}
      goal_to_goal:  {G1: {G2: 7.0}}

Fields unknown to this reader are ignored (the simulator's scenario extends this one). In an
explicit cost table a missing entry, or ``null``, is unreachable; ``goal_to_goal`` is read as
symmetric where only one direction is given. Errors name the file and the field.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from grammps.errors import InputError
from grammps.mission.ast import NAME_RE
from grammps.mission.metric import Metric, TravelCosts
from grammps.mission.parser import RESERVED_WORDS
from grammps.mission.reference import TableCosts
from grammps.planner.costs import EuclideanCosts

__all__ = [
    "CostTables",
    "GoalSpec",
    "RobotSpec",
    "Scenario",
    "format_validation_error",
    "load_yaml",
]


def _name(v: str) -> str:
    if not NAME_RE.match(v):
        raise ValueError(f"{v!r} is not a name (letters, digits and _, not starting with a digit)")
    if v in RESERVED_WORDS:
        raise ValueError(f"{v!r} is a word of the mission language and cannot be a name")
    return v


class _Model(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True)


class RobotSpec(_Model):
    """A robot: its name, start position and speed."""

    name: str
    position: tuple[float, float]
    speed: float = Field(1.0, gt=0, allow_inf_nan=False)

    _check_name = field_validator("name")(_name)


class GoalSpec(_Model):
    """A goal: its name and position."""

    name: str
    position: tuple[float, float]

    _check_name = field_validator("name")(_name)


_Table = dict[str, dict[str, float | None]]


class CostTables(_Model):
    """Explicit path costs (``null`` = unreachable)."""

    robot_to_goal: dict[str, dict[str, float | None]] = Field(default_factory=dict)
    goal_to_goal: dict[str, dict[str, float | None]] = Field(default_factory=dict)

    @field_validator("robot_to_goal", "goal_to_goal")
    @classmethod
    def _non_negative(
        cls, v: dict[str, dict[str, float | None]]
    ) -> dict[str, dict[str, float | None]]:
        for a, row in v.items():
            for b, c in row.items():
                if c is not None and not (c >= 0 and not math.isnan(c)):
                    raise ValueError(f"cost {a} -> {b} must be >= 0 or null, not {c}")
        return v


class Scenario(_Model):
    """A scenario: the team, the goals, an optional default mission and cost tables."""

    name: str = "scenario"
    robots: list[RobotSpec] = Field(min_length=1)
    goals: list[GoalSpec] = Field(default_factory=list)
    mission: str | None = None
    metric: str | None = None
    costs: CostTables | None = None

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        for kind, items in (("robot", self.robots), ("goal", self.goals)):
            seen: set[str] = set()
            for it in items:
                if it.name in seen:
                    raise ValueError(f"two {kind}s are named {it.name!r}")
                seen.add(it.name)
        if self.costs is not None:
            robots, goals = self.robot_names, set(self.goal_names)
            for r, row in self.costs.robot_to_goal.items():
                if r not in robots:
                    raise ValueError(f"costs.robot_to_goal names an unknown robot {r!r}")
                for g in row:
                    if g not in goals:
                        raise ValueError(f"costs.robot_to_goal.{r} names an unknown goal {g!r}")
            for a, row in self.costs.goal_to_goal.items():
                for g in [a, *row]:
                    if g not in goals:
                        raise ValueError(f"costs.goal_to_goal names an unknown goal {g!r}")
        if self.metric is not None:
            try:
                Metric.parse(self.metric)
            except InputError as exc:
                raise ValueError(str(exc)) from None
        return self

    @property
    def robot_names(self) -> list[str]:
        """Robot names in file order."""
        return [r.name for r in self.robots]

    @property
    def goal_names(self) -> list[str]:
        """Goal names in file order."""
        return [g.name for g in self.goals]

    def travel_costs(self) -> TravelCosts:
        """The scenario's costs: its tables when given, else straight-line distances."""
        speeds = {r.name: r.speed for r in self.robots}
        if self.costs is None:
            return EuclideanCosts(
                {r.name: r.position for r in self.robots},
                {g.name: g.position for g in self.goals},
                speeds,
            )
        inf = math.inf
        rc = {
            r: {g: (inf if c is None else c) for g, c in row.items()}
            for r, row in self.costs.robot_to_goal.items()
        }
        gc = {
            a: {b: (inf if c is None else c) for b, c in row.items()}
            for a, row in self.costs.goal_to_goal.items()
        }
        return TableCosts(rc, gc, speeds, symmetric=True)

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """Read and validate a scenario file; :class:`InputError` with the reason otherwise."""
        data = load_yaml(path)
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(format_validation_error(exc, str(path))) from None


def load_yaml(path: str | Path) -> Any:
    """The data of a YAML file, or :class:`InputError` naming the file, line and column."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"cannot read scenario file {str(path)!r}: {reason}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise InputError(f"{path}{where}: not valid YAML: {problem}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: a scenario file must be a mapping of fields (name, robots, ...)")
    return data


def format_validation_error(exc: ValidationError, source: str) -> str:
    """One paragraph: the file, then each problem as ``field.path: message``."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = err["msg"].removeprefix("Value error, ")
        lines.append(f"  {loc}: {msg}")
    n = len(lines)
    return f"{source}: invalid scenario ({n} problem{'s' if n > 1 else ''}):\n" + "\n".join(lines)
