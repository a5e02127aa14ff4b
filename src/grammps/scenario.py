"""Scenario files: robots, goals, the mission, and where the costs come from.

The format (docs/interfaces.md, "Scenario file"; YAML, and JSON is valid YAML)::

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

A field this reader does not know is refused with its path and the nearest known name
(``robots.0.sped: unknown field; did you mean 'speed'?``); the simulator's scenario
(:class:`grammps.sim.scenario.SimScenario`) extends this one with its own fields and refuses
unknown ones the same way. In an explicit cost table a missing entry, or ``null``, is
unreachable; ``goal_to_goal`` is read as symmetric where only one direction is given.

Every number is checked where it is read: finite, and within bounds that keep every later
sum, product and allocation sane (:data:`MAX_COORD`, :data:`MAX_LENGTH`, :data:`MIN_SPEED` ..
:data:`MAX_SPEED`, :data:`MAX_COST`). A file is read only up to :data:`MAX_FILE_BYTES`, nested
at most :data:`MAX_DEPTH` levels, with at most :data:`MAX_NODES` values (YAML aliases counted
each time they are used). Errors name the file and the field.
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidatorFunctionWrapHandler,
    WrapValidator,
    field_validator,
    model_validator,
)

from grammps.errors import InputError
from grammps.mission.ast import NAME_RE
from grammps.mission.errors import MissionSyntaxError
from grammps.mission.metric import Metric, TravelCosts
from grammps.mission.parser import RESERVED_WORDS, parse_mission
from grammps.mission.reference import TableCosts
from grammps.planner.costs import EuclideanCosts

__all__ = [
    "MAX_COORD",
    "MAX_COST",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_LENGTH",
    "MAX_NODES",
    "MAX_SEED",
    "MAX_SPEED",
    "MIN_SPEED",
    "WHOLE",
    "AmendmentSpec",
    "Coord",
    "CostTables",
    "GoalSpec",
    "Length",
    "RobotSpec",
    "Scenario",
    "Seed",
    "Speed",
    "StrictModel",
    "Vec2",
    "bounded",
    "check_seed",
    "format_validation_error",
    "load_yaml",
]

#: largest coordinate magnitude (metres) of any position, centre, corner or origin
MAX_COORD = 1e7
#: largest size, radius, length or distance (metres)
MAX_LENGTH = 1e7
#: the range of speeds (metres, or cost units, per second)
MIN_SPEED, MAX_SPEED = 1e-6, 1e6
#: largest explicit cost in a cost table (sums of many stay far from overflow)
MAX_COST = 1e12
#: largest seed: seeds are ``0 <= seed <= MAX_SEED`` (numpy's and the planner's range)
MAX_SEED = 2**63 - 1
#: largest scenario file read (bytes)
MAX_FILE_BYTES = 64 * 2**20
#: deepest nesting of lists and mappings in a scenario file
MAX_DEPTH = 64
#: most values (scalars, lists, mappings) in a scenario file, aliases counted each time used
MAX_NODES = 5_000_000

#: how many problems a validation message lists before it summarises the rest
_MAX_PROBLEMS = 20


def _g(x: float) -> str:
    """A number as people write it (``1e+07`` -> ``1e7``)."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _not_bool(v: Any) -> Any:
    if isinstance(v, bool):
        raise ValueError(f"must be a number, not {str(v).lower()}")
    return v


#: refuses booleans where a whole number is expected (pydantic would read them as 0 and 1)
WHOLE = BeforeValidator(_not_bool)


def bounded(lo: float, hi: float, *, lo_open: bool = False, unit: str = "") -> WrapValidator:
    """A validator for ``Annotated[float, ...]``: finite and within ``[lo, hi]``.

    ``(lo, hi]`` with ``lo_open``. Used for every number a scenario reads, so that a NaN, an
    infinity or an absurd magnitude is refused with the field's path; booleans are refused
    too (YAML's ``yes`` is not a number).
    """
    suffix = f" {unit}" if unit else ""
    left = "(" if lo_open else "["

    def check(v: Any, handler: ValidatorFunctionWrapHandler) -> float:
        _not_bool(v)
        x = float(handler(v))
        if not math.isfinite(x):
            raise ValueError(f"must be a finite number, not {x}")
        if (x <= lo if lo_open else x < lo) or x > hi:
            raise ValueError(f"must be in {left}{_g(lo)}, {_g(hi)}]{suffix}, not {_g(x)}")
        return x

    return WrapValidator(check)


#: a coordinate (metres)
Coord = Annotated[float, bounded(-MAX_COORD, MAX_COORD, unit="m")]
#: a point ``(x, y)``
Vec2 = tuple[Coord, Coord]
#: a positive size, radius or length (metres)
Length = Annotated[float, bounded(0.0, MAX_LENGTH, lo_open=True, unit="m")]
#: a speed
Speed = Annotated[float, bounded(MIN_SPEED, MAX_SPEED, unit="m/s")]
#: an explicit path cost
Cost = Annotated[float, bounded(0.0, MAX_COST)]


def check_seed(seed: object) -> int:
    """``seed`` if it is a whole number in ``[0, MAX_SEED]``; ``ValueError`` if not."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"a seed must be a whole number, not {seed!r}")
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"a seed must be a whole number in [0, 2**63 - 1], not {seed}")
    return int(seed)


#: a seed ``0 <= seed <= MAX_SEED``
Seed = Annotated[int, WHOLE, AfterValidator(check_seed)]


def _name(v: str) -> str:
    if not NAME_RE.match(v):
        shown = repr(v if len(v) <= 40 else v[:37] + "...")
        raise ValueError(
            f"{shown} is not a name (letters, digits and _, not starting with a digit)"
        )
    if v in RESERVED_WORDS:
        raise ValueError(f"{v!r} is a word of the mission language and cannot be a name")
    return v


class _Unknown:
    """The value of a field the model does not know, with the nearest known name.

    :class:`StrictModel` wraps unknown fields' values in it before pydantic refuses them
    (``extra_forbidden``), so that :func:`format_validation_error` can say what was meant.
    """

    __slots__ = ("known", "suggestion", "value")

    def __init__(self, value: Any, suggestion: str | None, known: list[str]) -> None:
        self.value = value
        self.suggestion = suggestion
        self.known = known

    def __repr__(self) -> str:
        return repr(self.value)

    @property
    def message(self) -> str:
        """``unknown field; did you mean 'x'?`` (or the known fields when nothing is close)."""
        if self.suggestion is not None:
            return f"unknown field; did you mean {self.suggestion!r}?"
        return "unknown field (known fields: " + ", ".join(self.known) + ")"


class StrictModel(BaseModel):
    """The base of every scenario schema: frozen, and refusing fields it does not know.

    An unknown field is reported with its path and the nearest known name
    (``robots.0.sensr: unknown field; did you mean 'sensor'?``). Subclass it for a schema of
    your own that reads and fails the same way.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _mark_unknown(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            return data
        known = list(cls.model_fields)
        unknown = [k for k in data if k not in cls.model_fields]
        if not unknown:
            return data
        out = dict(data)
        for k in unknown:
            close = difflib.get_close_matches(str(k), known, n=1, cutoff=0.6)
            out[k] = _Unknown(data[k], close[0] if close else None, known)
        return out


class RobotSpec(StrictModel):
    """A robot: its name, start position and speed."""

    name: str
    position: Vec2
    speed: Speed = 1.0

    _check_name = field_validator("name")(_name)


class GoalSpec(StrictModel):
    """A goal: its name and position."""

    name: str
    position: Vec2

    _check_name = field_validator("name")(_name)


_Table = dict[str, dict[str, Cost | None]]


class CostTables(StrictModel):
    """Explicit path costs (``null`` = unreachable), each in ``[0, MAX_COST]``."""

    robot_to_goal: _Table = Field(default_factory=dict)
    goal_to_goal: _Table = Field(default_factory=dict)


class AmendmentSpec(StrictModel):
    """A scheduled amendment: at ``time`` (seconds) the mission ``mission`` replaces what is
    left of the running one, with the new ``goals`` (names and positions) it names."""

    time: Annotated[float, bounded(0.0, MAX_LENGTH, unit="s")]
    mission: str
    goals: list[GoalSpec] = Field(default_factory=list)


class Scenario(StrictModel):
    """A scenario: the team, the goals, an optional default mission and cost tables, and the
    amendments scheduled while the mission runs."""

    name: str = "scenario"
    description: str | None = None
    robots: list[RobotSpec] = Field(min_length=1)
    goals: list[GoalSpec] = Field(default_factory=list)
    mission: str | None = None
    metric: str | None = None
    costs: CostTables | None = None
    amendments: list[AmendmentSpec] = Field(default_factory=list)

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
        problems = self._amendment_problems()
        if problems:
            raise ValueError("\n".join(problems))
        return self

    def amendment_order(self) -> list[int]:
        """The amendments' indices in the order they apply: by time, ties in file order."""
        return sorted(range(len(self.amendments)), key=lambda i: (self.amendments[i].time, i))

    def _amendment_problems(self) -> list[str]:
        """Each amendment's new goals (not a known goal moved, no name twice) and mission
        text (parsed against the robots and the goals known by then), in the order they
        apply; a mission error is the parser's, its source the field's path."""
        known: dict[str, tuple[float, float]] = {g.name: g.position for g in self.goals}
        out: list[str] = []
        for i in self.amendment_order():
            a = self.amendments[i]
            mine: set[str] = set()
            for j, g in enumerate(a.goals):
                where = f"amendments.{i}.goals.{j}"
                if g.name in mine:
                    out.append(f"{where}.name: two goals are named {g.name!r}")
                elif g.name in known and known[g.name] != g.position:
                    x, y = known[g.name]
                    out.append(
                        f"{where}.position: goal {g.name!r} is known at [{x:g}, {y:g}]: an "
                        "amendment cannot move it; give the new spot another name"
                    )
                mine.add(g.name)
            known.update({g.name: known.get(g.name, g.position) for g in a.goals})
            try:
                parse_mission(
                    a.mission,
                    robots=self.robot_names,
                    goals=list(known),
                    source=f"amendments.{i}.mission",
                )
            except MissionSyntaxError as exc:
                first, *rest = str(exc).splitlines()
                out.append("\n".join([first, *("  " + line for line in rest)]))
        return out

    @field_validator("metric")
    @classmethod
    def _check_metric(cls, v: str | None) -> str | None:
        if v is not None:
            try:
                Metric.parse(v)
            except InputError as exc:
                raise ValueError(str(exc)) from None
        return v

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
    def from_data(cls, data: Any, source: str) -> Scenario:
        """Validate the data of a scenario file; :class:`InputError` naming ``source``."""
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(format_validation_error(exc, source, data)) from None

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """Read and validate a scenario file; :class:`InputError` with the reason otherwise."""
        return cls.from_data(load_yaml(path), str(path))


# -- reading files -----------------------------------------------------------------------------

_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _where(path: str | Path, exc: object) -> str:
    """``path:line:column`` of a YAML error or a mark, or only ``path``."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None) or exc
    if hasattr(mark, "line") and hasattr(mark, "column"):
        return f"{path}:{mark.line + 1}:{mark.column + 1}"
    return str(path)


def _read_text(path: str | Path) -> str:
    try:
        # A FIFO nobody writes to would block open() for ever: open without blocking, then
        # read normally (a FIFO without a writer reads as empty; `--scenario <(gen)` works).
        nonblock = getattr(os, "O_NONBLOCK", 0)
        fd = os.open(path, os.O_RDONLY | nonblock)
        if nonblock:
            os.set_blocking(fd, True)
        with os.fdopen(fd, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        reason = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"cannot read scenario file {str(path)[:200]!r}: {reason}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise InputError(
            f"{path}: too large for a scenario file (more than {MAX_FILE_BYTES // 2**20} MiB)"
        )
    if b"\0" in raw:
        raise InputError(f"{path}: not a text file (it contains NUL bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputError(
            f"{path}:{line}:{col}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); "
            "scenario files are UTF-8"
        ) from None


def _check_depth(text: str, path: str | Path) -> None:
    """Refuse nesting deeper than :data:`MAX_DEPTH` before anything recursive reads it.

    The YAML event stream is produced without recursion, so this works at any depth.
    """
    depth = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_DEPTH:
                raise InputError(
                    f"{_where(path, event.start_mark)}: nested too deeply "
                    f"(more than {MAX_DEPTH} levels of lists and mappings)"
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _check_size(data: Any, path: str | Path) -> None:
    """Refuse data with more than :data:`MAX_NODES` values, aliases expanded (no recursion)."""
    stack = [data]
    count = 0
    while stack:
        node = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise InputError(
                f"{path}: too many values (more than {MAX_NODES:,}, YAML aliases counted "
                "each time they are used)"
            )
        if isinstance(node, dict):
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)


def load_yaml(path: str | Path) -> dict[str, Any]:
    """The data of a scenario file, or :class:`InputError` naming the file, line and column.

    Refuses files over :data:`MAX_FILE_BYTES`, text that is not UTF-8, nesting deeper than
    :data:`MAX_DEPTH`, more than :data:`MAX_NODES` values, an empty file and a file whose top
    level is not a mapping of fields.
    """
    text = _read_text(path)
    try:
        _check_depth(text, path)
        data = yaml.load(text, Loader=_Loader)  # a safe loader (CSafeLoader or SafeLoader)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or str(exc)
        if "nesting depth" in problem:  # libyaml's own limit, met while scanning ahead
            raise InputError(
                f"{_where(path, exc)}: nested too deeply (more than {MAX_DEPTH} levels of lists "
                "and mappings)"
            ) from None
        raise InputError(f"{_where(path, exc)}: not valid YAML: {problem}") from None
    except RecursionError:
        raise InputError(f"{path}: nested too deeply") from None
    if data is None:
        raise InputError(f"{path}: the scenario file is empty")
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise InputError(
            f"{path}: a scenario file must be a mapping of fields (name, robots, ...), "
            f"not a {'list' if kind == 'list' else 'single value'}"
        )
    _check_size(data, path)
    return data


# -- error messages ----------------------------------------------------------------------------


def _short(part: object) -> str:
    text = str(part)
    return text if len(text) <= 40 else text[:37] + "..."


_NO_DATA = object()


def _path(loc: tuple[Any, ...], data: Any) -> str:
    """The dotted path of an error location in the file's terms.

    Pydantic puts the tag of a union member into the location (``world.obstacles.0.circle.
    radius``); with the file's data at hand the parts that are not in it are dropped.
    """
    parts: list[str] = []
    node = data
    for i, p in enumerate(loc):
        if node is _NO_DATA or not isinstance(node, Mapping | list):
            parts.append(_short(p))
            node = _NO_DATA
            continue
        in_data = (isinstance(node, Mapping) and p in node) or (
            isinstance(node, list) and isinstance(p, int) and 0 <= p < len(node)
        )
        if in_data:
            node = node[p]
        elif i == len(loc) - 1 and isinstance(node, Mapping | list):
            pass  # a missing field: name it
        else:
            continue  # a union member's tag
        parts.append(_short(p))
    return ".".join(parts)


def format_validation_error(exc: ValidationError, source: str, data: Any = _NO_DATA) -> str:
    """One paragraph: the file, then each problem as ``field.path: message``.

    With the file's ``data``, locations are given in the file's terms (without union tags).
    Unknown fields get the nearest known name. At most 20 problems are listed.
    """
    lines: list[str] = []
    seen: set[str] = set()
    for err in exc.errors():
        loc = _path(tuple(err["loc"]), data)
        inp = err.get("input")
        if err["type"] == "extra_forbidden" and isinstance(inp, _Unknown):
            msgs = [inp.message]
        else:
            msgs = err["msg"].removeprefix("Value error, ").split("\n")
        for msg in msgs:
            if msg.startswith(" ") and lines:  # the rest of the problem before (a caret)
                lines[-1] += "\n  " + msg
                continue
            if loc:
                line = f"  {loc}: {msg}"
            elif err["type"] == "value_error":
                line = f"  {msg}"  # a check across fields: its message names them
            else:
                line = f"  (top level): {msg}"
            if line not in seen:  # the members of a union may say the same
                seen.add(line)
                lines.append(line)
    n = len(lines)
    more = ""
    if n > _MAX_PROBLEMS:
        more = f"\n  ... and {n - _MAX_PROBLEMS} more"
        lines = lines[:_MAX_PROBLEMS]
    head = f"{source}: invalid scenario ({n} problem{'s' if n > 1 else ''}):\n"
    return head + "\n".join(lines) + more
