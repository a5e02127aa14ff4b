"""The wire format between processes: msgpack envelopes, key names and sequence gaps.

A body on the network is one msgpack map: the *envelope* ``v`` (schema version,
:data:`SCHEMA_VERSION`), ``type`` (the message's registry name), ``sender``, ``seq`` (per sender
and topic, increasing from 1), ``time`` (mission time, seconds), optionally ``run`` (the
sender's incarnation: a larger run restarts the sender's numbering) and ``stamp`` (the sender's
wall clock at sending, UNIX seconds, for latency), then the message's own fields, every one of
them present and none other.

:func:`decode` checks everything (size, msgpack, envelope, version, type, every field's type
and range, finite numbers) and raises nothing but :class:`WireError`, whose ``code`` says which
check failed. :func:`encode` runs the same checks on what it sends, so a peer never drops what
this side wrote.

Keys: every key is under ``grammps/<mission-id>/``; :func:`topic_key`, :func:`alive_key` and
:func:`history_key` build them from checked parts and :func:`parse_key` reads them back. Mission
ids, robot names and topics cannot carry the key-expression characters ``*``, ``$``, ``#``,
``?`` or an empty chunk.

:class:`GapTracker` follows one sender's ``seq`` on one topic and reports what is missing.

Examples
--------
>>> from grammps.intercom.messages import GoalArrival
>>> body = encode(GoalArrival("R1", 12.5, robot="R1", goal="G2"), seq=3)
>>> env = decode(body)
>>> env.seq, env.message.goal
(3, 'G2')
>>> try:
...     decode(b"\\x93garbage")
... except WireError as exc:
...     print(exc.code)
msgpack
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any, Final

import msgpack  # type: ignore[import-untyped]
import numpy as np

from grammps.intercom.messages import (
    ArcSet,
    Assignment,
    ClearFootprint,
    GoalArrival,
    MapUpdate,
    Message,
    MissionState,
    NodeEvent,
    NodeReport,
    OperatorRequest,
    Part,
    PathCosts,
    Pose,
    RobotStatus,
    Votes,
)

__all__ = [
    "ENVELOPE_FIELDS",
    "KEY_ROOT",
    "MAX_BODY_BYTES",
    "MAX_NAME_LEN",
    "MAX_PARTS",
    "MAX_PART_BYTES",
    "MAX_SEQ",
    "MAX_STR",
    "MAX_TEXT",
    "SCHEMA_VERSION",
    "TOPIC_TYPES",
    "WIRE_ERROR_CODES",
    "Envelope",
    "GapTracker",
    "ParsedKey",
    "SeqVerdict",
    "WireError",
    "alive_key",
    "alive_pattern",
    "check_mission_id",
    "check_name",
    "check_topic",
    "check_topic_message",
    "decode",
    "encode",
    "history_key",
    "history_pattern",
    "message_fields",
    "mission_prefix",
    "optional_fields",
    "parse_key",
    "topic_key",
    "topic_pattern",
    "wire_types",
]

#: the schema version this code writes and the only one it reads
SCHEMA_VERSION: Final = 1
#: largest body accepted or sent, in bytes
MAX_BODY_BYTES: Final = 1 << 20
#: longest robot, goal or sender name and mission id
MAX_NAME_LEN: Final = 64
#: largest ``seq`` and ``run``
MAX_SEQ: Final = 2**63 - 1
#: the first key chunk
KEY_ROOT: Final = "grammps"
#: envelope fields (``run`` and ``stamp`` optional), in writing order
ENVELOPE_FIELDS: Final = ("v", "type", "sender", "seq", "time", "run", "stamp")

#: longest list in a message (shared-map cells of one change, arcs, votes, route)
MAX_LIST: Final = 1 << 18
#: largest world coordinate, length or speed magnitude (metres, m/s, 1/m)
MAX_COORD: Final = 1e9
#: largest mission time and UNIX stamp (seconds)
MAX_TIME: Final = 1e11
#: largest path cost a table carries (world units; caution costs and long detours included)
MAX_PATH_COST: Final = 1e18
#: largest shared-map row or column
MAX_CELL: Final = 2**31 - 1
#: votes may exceed [-1, 1] by this much (rounding)
VOTE_SLACK: Final = 1e-9
#: longest string of most fields (names are shorter still: :data:`MAX_NAME_LEN`)
MAX_STR: Final = 256
#: longest string of all: a mission's text in the mission state
MAX_TEXT: Final = 1 << 16
#: deepest nesting of free-form data (event fields, statistics)
MAX_DEPTH: Final = 8
_MAX_MAP: Final = 64
_MAX_TOPIC_CHUNKS: Final = 4

#: what :attr:`WireError.code` can be
WIRE_ERROR_CODES: Final = (
    "size",
    "msgpack",
    "envelope",
    "version",
    "type",
    "schema",
    "key",
    "part",
    "auth",
)

_NAME_RE: Final = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_MISSION_RE: Final = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]*\Z")
_CHUNK_RE: Final = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]*\Z")
#: first topic chunks that belong to the transport itself
_RESERVED_TOPICS: Final = frozenset({"alive", "history", "from"})


class WireError(ValueError):
    """A body or key that does not pass the wire checks.

    Parameters
    ----------
    code
        Which check failed, one of :data:`WIRE_ERROR_CODES` (counted by transports).
    detail
        What was wrong, for people (short: values are shown truncated).
    sender
        The envelope's sender when it could be read (for the log line), else None.
    """

    def __init__(self, code: str, detail: str, *, sender: str | None = None) -> None:
        super().__init__(f"{code}: {detail}")
        self.code = code
        self.detail = detail
        self.sender = sender

    @property
    def reason(self) -> str:
        """``"<code>: <detail>"``."""
        return f"{self.code}: {self.detail}"


def _show(v: object) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


# ----------------------------------------------------------------------------- field checks

#: a field check: (value, field path) -> the plain value, or WireError("schema", ...)
_Check = Callable[[Any, str], Any]


def _bad(where: str, what: str, v: object) -> WireError:
    return WireError("schema", f"{where} must be {what}, got {_show(v)}")


def _float(lo: float, hi: float) -> _Check:
    what = f"a finite number in [{lo:g}, {hi:g}]"

    def check(v: Any, where: str) -> float:
        if type(v) is not float:
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise _bad(where, what, v)
            v = float(v)
        if not lo <= v <= hi:  # also refuses NaN
            raise _bad(where, what, v)
        return float(v)

    return check


def _int(lo: int, hi: int) -> _Check:
    what = f"a whole number in [{lo}, {hi}]"

    def check(v: Any, where: str) -> int:
        if type(v) is not int:
            if isinstance(v, bool) or not isinstance(v, numbers.Integral):
                raise _bad(where, what, v)
            v = int(v)
        if not lo <= v <= hi:
            raise _bad(where, what, v)
        return int(v)

    return check


def _bool(v: Any, where: str) -> bool:
    if type(v) is not bool:
        if isinstance(v, np.bool_):  # numpy's, when sending
            return bool(v)
        raise _bad(where, "true or false", v)
    return v


def _name(v: Any, where: str) -> str:
    if type(v) is not str or len(v) > MAX_NAME_LEN or not _NAME_RE.match(v):
        raise _bad(where, f"a name (letters, digits, _; at most {MAX_NAME_LEN})", v)
    return v


def _optional(check: _Check) -> _Check:
    def opt(v: Any, where: str) -> Any:
        return None if v is None else check(v, where)

    return opt


def _choice(*options: str) -> _Check:
    what = "one of " + ", ".join(repr(o) for o in options)

    def check(v: Any, where: str) -> str:
        if type(v) is not str or v not in options:
            raise _bad(where, what, v)
        return v

    return check


def _list(item: _Check, lo: int = 0, hi: int = MAX_LIST) -> _Check:
    def check(v: Any, where: str) -> list[Any]:
        if not isinstance(v, list | tuple):
            raise _bad(where, "a list", v)
        if not lo <= len(v) <= hi:
            raise _bad(where, f"a list of {lo} to {hi} items", f"{len(v)} items")
        inner = where + "[]"
        return [item(x, inner) for x in v]

    return check


def _vec(item: _Check, n: int) -> _Check:
    def check(v: Any, where: str) -> list[Any]:
        if not isinstance(v, list | tuple) or len(v) != n:
            raise _bad(where, f"a list of {n} items", v)
        return [item(x, where) for x in v]

    return check


def _cells(v: Any, where: str) -> list[list[int]]:
    """``[[row, col], ...]`` (the hot path of map changes: one pass over plain lists)."""
    if not isinstance(v, list | tuple):
        raise _bad(where, "a list", v)
    if len(v) > MAX_LIST:
        raise _bad(where, f"a list of at most {MAX_LIST} cells", f"{len(v)} cells")
    if type(v) is list and all(
        type(c) is list
        and len(c) == 2
        and type(c[0]) is int
        and type(c[1]) is int
        and 0 <= c[0] <= MAX_CELL
        and 0 <= c[1] <= MAX_CELL
        for c in v
    ):
        return v
    return [_CELL(c, where + "[]") for c in v]


def _bools(v: Any, where: str) -> list[bool]:
    if type(v) is list and len(v) <= MAX_LIST and all(type(x) is bool for x in v):
        return v
    return _BOOLS(v, where)  # type: ignore[no-any-return]


def _nan_vetoes(fields: dict[str, Any]) -> None:
    """When sending: NaN votes are vetoes (None), as ``Message.to_dict`` writes them."""
    v = fields.get("votes")
    if isinstance(v, list | tuple):
        fields["votes"] = [None if isinstance(x, float) and math.isnan(x) else x for x in v]


def _text(limit: int) -> _Check:
    def check(v: Any, where: str) -> str:
        if type(v) is not str or len(v.encode("utf-8", "surrogatepass")) > limit:
            raise _bad(where, f"a string of at most {limit} bytes", v)
        return v

    return check


def _tuple(*items: _Check) -> _Check:
    """A list of exactly ``len(items)`` values, each checked by its own check."""

    def check(v: Any, where: str) -> list[Any]:
        if not isinstance(v, list | tuple) or len(v) != len(items):
            raise _bad(where, f"a list of {len(items)} items", v)
        return [c(x, where) for c, x in zip(items, v, strict=True)]

    return check


def _name_map(value: _Check) -> _Check:
    """A map from names to values each checked by ``value``."""

    def check(v: Any, where: str) -> dict[str, Any]:
        if not isinstance(v, dict):
            raise _bad(where, "a map of names", v)
        return {_name(k, where + " key"): value(x, f"{where}[{k}]") for k, x in v.items()}

    return check


_PLAIN_INT: Final = _int(-(2**63), 2**64 - 1)
_PLAIN_FLOAT: Final = _float(-1e300, 1e300)
_PLAIN_STR: Final = _text(MAX_STR)


def _plain_data(v: Any, where: str, depth: int = 0) -> Any:
    """Free-form plain data (event fields, statistics): null, booleans, finite numbers,
    strings of at most 256 bytes, lists, and maps with string keys, at most
    :data:`MAX_DEPTH` deep."""
    if v is None or type(v) is bool:
        return v
    if type(v) is int:
        return _PLAIN_INT(v, where)
    if type(v) is float:
        return _PLAIN_FLOAT(v, where)
    if type(v) is str:
        return _PLAIN_STR(v, where)
    if depth >= MAX_DEPTH:
        raise _bad(where, f"data at most {MAX_DEPTH} levels deep", "deeper")
    if isinstance(v, list | tuple):
        return [_plain_data(x, where + "[]", depth + 1) for x in v]
    if isinstance(v, dict):
        out = {}
        for k, x in v.items():
            out[_PLAIN_STR(k, where + " key")] = _plain_data(x, f"{where}.{k}", depth + 1)
        return out
    if isinstance(v, np.generic):  # numpy's, when sending
        return _plain_data(v.item(), where, depth)
    raise _bad(where, "plain data (null, booleans, numbers, strings, lists, maps)", v)


def _plain_map(v: Any, where: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise _bad(where, "a map", v)
    out: dict[str, Any] = _plain_data(v, where)
    return out


_CELL: Final = _vec(_int(0, MAX_CELL), 2)
_BOOLS: Final = _list(_bool)
_VOTE: Final = _float(-1.0 - VOTE_SLACK, 1.0 + VOTE_SLACK)
_COORD: Final = _float(-MAX_COORD, MAX_COORD)
_SIZE: Final = _float(0.0, MAX_COORD)
_POINT: Final = _vec(_COORD, 2)
_TIME: Final = _float(0.0, MAX_TIME)
#: a path's cost (a length in world units; ``None`` on the wire: unreachable)
_PATH_COST: Final = _float(0.0, MAX_PATH_COST)
_SEQ: Final = _int(1, MAX_SEQ)
_RUN: Final = _int(0, MAX_SEQ)

_Schema = tuple[tuple[str, _Check], ...]


#: the most parts one body is cut into, and the largest part's data (bytes)
MAX_PARTS: Final = 65536
MAX_PART_BYTES: Final = 1 << 20


def _data(v: Any, where: str) -> bytes:
    if not isinstance(v, bytes) or not 0 < len(v) <= MAX_PART_BYTES:
        raise _bad(where, f"1 to {MAX_PART_BYTES:,} bytes (msgpack bin)", v)
    return v


def _part_index(fields: dict[str, Any]) -> None:
    if fields["index"] >= fields["count"]:
        raise WireError("schema", f"part {fields['index']} of {fields['count']}")


def _same_length(a: str, b: str) -> Callable[[dict[str, Any]], None]:
    def check(fields: dict[str, Any]) -> None:
        if len(fields[a]) != len(fields[b]):
            raise WireError(
                "schema", f"{b} has {len(fields[b])} items but {a} has {len(fields[a])}"
            )

    return check


#: per wire type: the message class, its fields' checks (every field but sender and time)
_SCHEMAS: Final[dict[str, tuple[type[Message], _Schema]]] = {
    MapUpdate.type_name: (MapUpdate, (("cells", _cells), ("obstacle", _bools))),
    ClearFootprint.type_name: (ClearFootprint, (("polygon", _list(_POINT, 3, 4096)),)),
    Pose.type_name: (
        Pose,
        (
            ("x", _COORD),
            ("y", _COORD),
            ("heading", _COORD),
            ("speed", _COORD),
            ("moving", _bool),
            ("priority", _int(-(2**31), 2**31 - 1)),
            ("radius", _SIZE),
            ("length", _SIZE),
            ("width", _SIZE),
        ),
    ),
    ArcSet.type_name: (
        ArcSet,
        (("arcs", _list(_vec(_COORD, 3), 0, 4096)),),
    ),
    Votes.type_name: (
        Votes,
        (
            ("robot", _name),
            ("goal", _name),
            ("pose", _vec(_COORD, 3)),
            ("votes", _list(_optional(_VOTE))),
        ),
    ),
    Assignment.type_name: (
        Assignment,
        (
            ("robot", _name),
            ("goal", _optional(_name)),
            ("route", _list(_name, 0, 65536)),
            ("aside", _optional(_POINT)),
        ),
    ),
    GoalArrival.type_name: (GoalArrival, (("robot", _name), ("goal", _name))),
    Part.type_name: (
        Part,
        (("index", _int(0, MAX_PARTS - 1)), ("count", _int(2, MAX_PARTS)), ("data", _data)),
    ),
    RobotStatus.type_name: (RobotStatus, (("robot", _name), ("state", _choice("ok", "failed")))),
    MissionState.type_name: (
        MissionState,
        (
            ("term", _int(0, MAX_SEQ)),
            ("revision", _int(0, MAX_SEQ)),
            ("leader", _name),
            ("start", _TIME),
            ("scale", _float(1e-6, 1e6)),
            ("mission", _text(MAX_TEXT)),
            ("visits", _list(_tuple(_name, _name, _TIME), 0, 65536)),
            ("failed", _list(_name, 0, 4096)),
            ("failed_times", _list(_TIME, 0, 4096)),
            ("lost", _list(_name, 0, 4096)),
            ("plan", _name_map(_list(_name, 0, 65536))),
            ("assigned", _name_map(_optional(_name))),
            ("holding", _name_map(_name)),
            ("acked", _list(_tuple(_name, _name, _TIME), 0, 65536)),
            ("leaders", _list(_tuple(_name, _TIME), 0, 65536)),
            ("status", _choice("starting", "running", "complete", "incomplete")),
            ("end_time", _optional(_TIME)),
            ("unreachable", _list(_name, 0, 65536)),
            ("replans", _int(0, MAX_SEQ)),
            ("mission_since", _TIME),
            ("mission_from", _int(0, 65536)),
            ("added_goals", _name_map(_POINT)),
            ("scheduled", _int(0, 65536)),
            ("remaining", _text(MAX_TEXT)),
            ("cost", _optional(_float(0.0, 1e300))),
        ),
    ),
    OperatorRequest.type_name: (
        OperatorRequest,
        (
            ("request", _int(0, MAX_SEQ)),
            ("action", _choice("amend", "fail")),
            ("mission", _text(MAX_TEXT)),
            ("goals", _name_map(_POINT)),
            ("robot", _optional(_name)),
        ),
    ),
    PathCosts.type_name: (
        PathCosts,
        (
            ("version", _int(0, MAX_SEQ)),
            ("robots", _list(_name, 0, 65536)),
            ("goals", _list(_name, 0, 65536)),
            ("hosted", _list(_name, 0, 65536)),
            ("robot_costs", _list(_list(_optional(_PATH_COST)))),
            ("goal_costs", _list(_list(_optional(_PATH_COST)))),
        ),
    ),
    NodeEvent.type_name: (NodeEvent, (("event", _name), ("data", _plain_map))),
    NodeReport.type_name: (
        NodeReport,
        (
            ("robot", _name),
            ("exit", _int(0, 255)),
            ("state", _PLAIN_STR),
            ("pose", _list(_COORD, 0, 3)),
            ("distance", _SIZE),
            ("collisions", _int(0, MAX_SEQ)),
            ("too_close", _int(0, MAX_SEQ)),
            ("min_gap", _optional(_float(-MAX_COORD, MAX_COORD))),
            ("stats", _plain_map),
        ),
    ),
}


def _present(schemas: dict[str, tuple[type[Message], _Schema]]) -> None:
    """Keep only the fields each message class has (a field added to a schema before its class
    is not sent nor read; the tests compare both)."""
    for kind, (cls, schema) in schemas.items():
        names = {f.name for f in dataclasses.fields(cls)}
        schemas[kind] = (cls, tuple((n, c) for n, c in schema if n in names))


_present(_SCHEMAS)

#: what :func:`encode` does to a type's fields before checking them
_PREPARE: Final[dict[str, Callable[[dict[str, Any]], None]]] = {Votes.type_name: _nan_vetoes}


def _cost_rows(fields: dict[str, Any]) -> None:
    """A path-cost table: one row per hosted goal, one cost per robot and per goal."""
    for rows, cols in (("robot_costs", "robots"), ("goal_costs", "goals")):
        if len(fields[rows]) != len(fields["hosted"]):
            raise WireError(
                "schema", f"{rows} has {len(fields[rows])} rows for {len(fields['hosted'])} goals"
            )
        for i, row in enumerate(fields[rows]):
            if len(row) != len(fields[cols]):
                raise WireError(
                    "schema", f"{rows}[{i}] has {len(row)} costs for {len(fields[cols])} {cols}"
                )


#: per wire type, the fields a body may leave out, and their values then: fields added after
#: the first version, which :func:`encode` leaves out while they hold these values (so that
#: older readers keep reading what does not use them)
_OPTIONAL: Final[dict[str, dict[str, Any]]] = {
    MissionState.type_name: {
        "mission_since": 0.0,
        "mission_from": 0,
        "added_goals": {},
        "scheduled": 0,
        "remaining": "",
        "cost": None,
    },
}

#: checks across fields of one type
_CROSS: Final[dict[str, Callable[[dict[str, Any]], None]]] = {
    MapUpdate.type_name: _same_length("cells", "obstacle"),
    MissionState.type_name: _same_length("failed", "failed_times"),
    PathCosts.type_name: _cost_rows,
    Part.type_name: _part_index,
}

#: topic -> wire types allowed on it; ``votes`` stands for every ``votes/<robot>`` (where the
#: message's ``robot`` must be that robot). Other topics carry any type.
TOPIC_TYPES: Final[dict[str, frozenset[str]]] = {
    "map": frozenset({MapUpdate.type_name, ClearFootprint.type_name}),
    "pose": frozenset({Pose.type_name}),
    "arcs": frozenset({ArcSet.type_name}),
    "votes": frozenset({Votes.type_name}),
    "assign": frozenset({Assignment.type_name}),
    "status": frozenset({GoalArrival.type_name, RobotStatus.type_name}),
    "state": frozenset({MissionState.type_name}),
    "events": frozenset({NodeEvent.type_name}),
    "report": frozenset({NodeReport.type_name}),
    "costs": frozenset({PathCosts.type_name}),
    "operator": frozenset({OperatorRequest.type_name}),
}


def optional_fields(type_name: str) -> dict[str, Any]:
    """The fields of ``type_name`` a body may leave out, and the values they then take (a body
    :func:`encode` writes leaves them out while they hold these values)."""
    return dict(_OPTIONAL.get(type_name, {}))


def wire_types() -> dict[str, type[Message]]:
    """Every wire type name and its message class."""
    return {name: cls for name, (cls, _) in _SCHEMAS.items()}


def message_fields(type_name: str) -> tuple[str, ...]:
    """The fields a body of ``type_name`` carries after the envelope, in writing order."""
    return tuple(name for name, _ in _SCHEMAS[type_name][1])


# ----------------------------------------------------------------------------- envelope


@dataclass(frozen=True)
class Envelope:
    """A decoded body: the message and the envelope's numbering.

    ``sender``, ``time`` and ``type`` are the message's own.
    """

    message: Message
    seq: int
    run: int = 0
    stamp: float | None = None

    @property
    def sender(self) -> str:
        """Who sent it."""
        return self.message.sender

    @property
    def type(self) -> str:
        """Its wire type name."""
        return self.message.type_name


def _fields_of(type_name: str, data: dict[str, Any]) -> dict[str, Any]:
    _, schema = _SCHEMAS[type_name]
    optional = _OPTIONAL.get(type_name, {})
    out = {
        name: check(data[name], name) if name in data else optional[name] for name, check in schema
    }
    cross = _CROSS.get(type_name)
    if cross is not None:
        cross(out)
    return out


def encode(
    message: Message,
    *,
    seq: int,
    run: int = 0,
    stamp: float | None = None,
    max_bytes: int = MAX_BODY_BYTES,
) -> bytes:
    """The body of ``message`` with envelope ``seq``, ``run`` and ``stamp``.

    Raises
    ------
    WireError
        When the message would fail a receiver's checks (a non-finite coordinate, a bad name,
        too large: ``code`` as :func:`decode` would give). NaN votes are sent as vetoes
        (``nil``), as :meth:`~grammps.intercom.messages.Message.to_dict` writes them.
    """
    kind = message.type_name
    if kind not in _SCHEMAS:
        raise WireError("type", f"no wire schema for message type {kind!r}")
    sender = _name(message.sender, "sender")
    body: dict[str, Any] = {
        "v": SCHEMA_VERSION,
        "type": kind,
        "sender": sender,
        "seq": _SEQ(seq, "seq"),
        "time": _TIME(message.time, "time"),
    }
    if run:
        body["run"] = _RUN(run, "run")
    if stamp is not None:
        body["stamp"] = _TIME(stamp, "stamp")
    raw = {f.name: getattr(message, f.name) for f in dataclasses.fields(message)}
    prepare = _PREPARE.get(kind)
    if prepare is not None:
        prepare(raw)
    fields = _fields_of(kind, raw)
    for name, default in _OPTIONAL.get(kind, {}).items():
        if fields[name] == default:
            del fields[name]
    body.update(fields)
    out: bytes = msgpack.packb(body, use_bin_type=True)
    if len(out) > max_bytes:
        raise WireError(
            "size", f"{kind} body of {len(out)} bytes exceeds {max_bytes}", sender=sender
        )
    return out


_UNPACK_ERRORS: Final = (
    ValueError,
    TypeError,
    OverflowError,
    RecursionError,
    msgpack.UnpackException,
)


def decode(body: bytes | bytearray | memoryview, *, max_bytes: int = MAX_BODY_BYTES) -> Envelope:
    """The envelope and message in ``body``, after every check.

    Raises
    ------
    WireError
        For anything wrong, and nothing else: ``code`` ``"size"`` (over ``max_bytes``),
        ``"msgpack"`` (not one msgpack value), ``"envelope"`` (not a map, envelope field
        missing or malformed, unknown or missing fields), ``"version"``, ``"type"`` (unknown
        type), ``"schema"`` (a field's type or range).
    """
    if not isinstance(body, bytes | bytearray | memoryview):
        raise WireError("msgpack", f"a body is bytes, not {type(body).__name__}")
    if len(body) > max_bytes:
        raise WireError("size", f"{len(body)} bytes exceeds {max_bytes}")
    try:
        data = msgpack.unpackb(
            body,
            raw=False,
            use_list=True,
            strict_map_key=True,
            max_str_len=MAX_TEXT,
            max_bin_len=MAX_PART_BYTES,  # a part's data; no other field takes bytes
            max_ext_len=0,
            max_map_len=_MAX_MAP,
            max_array_len=MAX_LIST,
        )
    except _UNPACK_ERRORS as exc:
        raise WireError("msgpack", f"the body is not one msgpack value ({exc})") from None
    if not isinstance(data, dict):
        raise WireError("envelope", f"a body is a msgpack map, not {type(data).__name__}")
    raw_sender = data.get("sender")
    sender = raw_sender if isinstance(raw_sender, str) and _NAME_RE.match(raw_sender) else None
    try:
        return _decode_map(data, sender)
    except WireError as exc:
        if exc.sender is None:
            exc.sender = sender
        raise


def _decode_map(data: dict[str, Any], sender: str | None) -> Envelope:
    for key in ("v", "type", "sender", "seq", "time"):
        if key not in data:
            raise WireError("envelope", f"no {key!r} field")
    v = data["v"]
    if type(v) is not int or v != SCHEMA_VERSION:
        raise WireError("version", f"schema version {_show(v)} (this side reads {SCHEMA_VERSION})")
    kind = data["type"]
    if type(kind) is not str or kind not in _SCHEMAS:
        raise WireError("type", f"unknown message type {_show(kind)}")
    try:
        name = _name(data["sender"], "sender")
        seq = _SEQ(data["seq"], "seq")
        t = _TIME(data["time"], "time")
        run = _RUN(data.get("run", 0), "run")
        stamp = data.get("stamp")
        if stamp is not None:
            stamp = _TIME(stamp, "stamp")
    except WireError as exc:
        raise WireError("envelope", exc.detail) from None
    cls, schema = _SCHEMAS[kind]
    optional = _OPTIONAL.get(kind, {})
    left_out = sum(1 for n in optional if n not in data)
    expected = len(schema) - left_out + 5 + ("run" in data) + ("stamp" in data)
    if len(data) != expected:
        known = set(ENVELOPE_FIELDS) | {n for n, _ in schema}
        extra = sorted(str(k) for k in data if k not in known)
        missing = [n for n, _ in schema if n not in data and n not in optional]
        parts = []
        if missing:
            parts.append("missing " + ", ".join(missing))
        if extra:
            parts.append("unknown " + ", ".join(_show(k) for k in extra[:5]))
        raise WireError("envelope", f"{kind}: " + "; ".join(parts))
    fields = _fields_of(kind, data)
    message = cls(name, t, **fields)
    return Envelope(message, seq, run, stamp)


# ----------------------------------------------------------------------------- keys


def check_name(name: object, what: str = "robot name") -> str:
    """``name`` if it is a robot (or sender, goal) name; else :class:`WireError` ``"key"``.

    A name is letters, digits and ``_``, not starting with a digit, at most
    :data:`MAX_NAME_LEN` characters: it is one key chunk and holds no wildcard.
    """
    if not isinstance(name, str) or len(name) > MAX_NAME_LEN or not _NAME_RE.match(name):
        raise WireError(
            "key",
            f"{_show(name)} is not a {what} (letters, digits and _, not starting with a digit, "
            f"at most {MAX_NAME_LEN} characters)",
        )
    return name


def check_mission_id(mission: object) -> str:
    """``mission`` if it is a mission id (letters, digits, ``_``, ``-``; not starting with ``-``;
    at most :data:`MAX_NAME_LEN`); else :class:`WireError` ``"key"``."""
    if (
        not isinstance(mission, str)
        or len(mission) > MAX_NAME_LEN
        or not _MISSION_RE.match(mission)
    ):
        raise WireError(
            "key",
            f"{_show(mission)} is not a mission id (letters, digits, _ and -, not starting "
            f"with -, at most {MAX_NAME_LEN} characters)",
        )
    return mission


def check_topic(topic: object) -> str:
    """``topic`` if it is a topic: 1 to 4 chunks joined by ``/``, each of letters, digits,
    ``_`` and ``-``, the first not ``alive``, ``history`` or ``from``; else :class:`WireError`
    ``"key"``."""
    if not isinstance(topic, str) or len(topic) > 4 * (MAX_NAME_LEN + 1):
        raise WireError("key", f"{_show(topic)} is not a topic")
    chunks = topic.split("/")
    if (
        len(chunks) > _MAX_TOPIC_CHUNKS
        or chunks[0] in _RESERVED_TOPICS
        or not all(len(c) <= MAX_NAME_LEN and _CHUNK_RE.match(c) for c in chunks)
    ):
        raise WireError(
            "key",
            f"{_show(topic)} is not a topic (1 to {_MAX_TOPIC_CHUNKS} chunks of letters, "
            "digits, _ and -, joined by /; not alive/..., history/... or from/...)",
        )
    return topic


def check_topic_message(topic: str, message: Message) -> None:
    """:class:`WireError` ``"schema"`` when ``message`` may not travel on ``topic``
    (:data:`TOPIC_TYPES`; on ``votes/<robot>`` only votes for that robot)."""
    head, _, rest = topic.partition("/")
    allowed = TOPIC_TYPES.get(head)
    if allowed is None:
        return
    if message.type_name not in allowed:
        raise WireError("schema", f"a {message.type_name} message may not travel on {topic!r}")
    if head == "votes" and getattr(message, "robot", None) != rest:
        raise WireError(
            "schema",
            f"votes for {_show(getattr(message, 'robot', None))} may not travel on {topic!r}",
        )


def mission_prefix(mission: str) -> str:
    """``grammps/<mission>``."""
    return f"{KEY_ROOT}/{check_mission_id(mission)}"


def topic_key(mission: str, topic: str, sender: str) -> str:
    """The key ``sender`` publishes ``topic`` under: ``grammps/<mission>/from/<sender>/<topic>``.

    The sender is in the key so that access control can let each robot publish under its own
    keys only (a receiver drops a body whose envelope names another sender than its key)."""
    return f"{mission_prefix(mission)}/from/{check_name(sender, 'sender')}/{check_topic(topic)}"


def topic_pattern(mission: str, topic: str) -> str:
    """The key expression of every sender's ``topic``: ``grammps/<mission>/from/*/<topic>``."""
    return f"{mission_prefix(mission)}/from/*/{check_topic(topic)}"


def alive_key(mission: str, robot: str) -> str:
    """The liveliness token of ``robot``: ``grammps/<mission>/alive/<robot>``."""
    return f"{mission_prefix(mission)}/alive/{check_name(robot)}"


def alive_pattern(mission: str) -> str:
    """The key expression of every robot's token: ``grammps/<mission>/alive/*``."""
    return f"{mission_prefix(mission)}/alive/*"


def history_key(mission: str, sender: str, topic: str) -> str:
    """Where ``sender``'s past messages on ``topic`` are asked for:
    ``grammps/<mission>/history/<sender>/<topic>``."""
    return f"{mission_prefix(mission)}/history/{check_name(sender, 'sender')}/{check_topic(topic)}"


def history_pattern(mission: str) -> str:
    """The key expression a history queryable answers: ``grammps/<mission>/history/**``."""
    return f"{mission_prefix(mission)}/history/**"


@dataclass(frozen=True)
class ParsedKey:
    """A key read back: ``kind`` is ``"topic"``, ``"alive"`` or ``"history"``."""

    mission: str
    kind: str
    topic: str | None = None
    robot: str | None = None


def parse_key(key: str) -> ParsedKey:
    """The parts of a key built by :func:`topic_key`, :func:`alive_key` or
    :func:`history_key` (:class:`WireError` ``"key"`` for anything else)."""
    if not isinstance(key, str) or len(key) > 1024:
        raise WireError("key", f"{_show(key)} is not a grammps key")
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != KEY_ROOT:
        raise WireError("key", f"{_show(key)} is not under {KEY_ROOT}/<mission>/")
    mission = check_mission_id(parts[1])
    rest = parts[2:]
    if rest[0] == "alive":
        if len(rest) != 2:
            raise WireError("key", f"{_show(key)}: an alive key is alive/<robot>")
        return ParsedKey(mission, "alive", robot=check_name(rest[1]))
    kind = {"history": "history", "from": "topic"}.get(rest[0])
    if kind is not None:  # <history|from>/<sender>/<topic>
        if len(rest) < 3:
            raise WireError("key", f"{_show(key)}: a {kind} key is {rest[0]}/<sender>/<topic>")
        return ParsedKey(
            mission,
            kind,
            topic=check_topic("/".join(rest[2:])),
            robot=check_name(rest[1], "sender"),
        )
    raise WireError("key", f"{_show(key)} is not a topic, alive or history key")


# ----------------------------------------------------------------------------- gaps


class SeqVerdict(Enum):
    """What one ``seq`` was to a :class:`GapTracker`."""

    NEW = "new"  # above every seq seen so far (a gap may have opened below it)
    FILL = "fill"  # one of the missing ones
    DUPLICATE = "duplicate"  # seen before, given up on, or too old to track


class GapTracker:
    """Follows one stream's ``seq`` (one sender, one topic) and knows which are missing.

    Parameters
    ----------
    first
        The first seq the stream should have (1: a receiver that starts late misses the
        earlier ones and asks for them).
    max_gap
        A jump forward by more than this tracks only the last ``max_gap`` seqs below it as
        missing (the older ones are counted in :attr:`abandoned`).
    max_ranges
        At most this many missing ranges are kept; the oldest are abandoned.

    Examples
    --------
    >>> g = GapTracker()
    >>> [g.feed(s).value for s in (1, 2, 5, 3, 3)]
    ['new', 'new', 'new', 'fill', 'duplicate']
    >>> g.missing()
    [(4, 4)]
    """

    def __init__(self, first: int = 1, *, max_gap: int = 65536, max_ranges: int = 1024) -> None:
        if first < 1 or max_gap < 1 or max_ranges < 1:
            raise ValueError("GapTracker: first, max_gap and max_ranges must be >= 1")
        self.highest = first - 1
        self.max_gap = max_gap
        self.max_ranges = max_ranges
        self._gaps: list[list[int]] = []  # sorted, disjoint, inclusive [lo, hi]
        self.abandoned = 0

    def feed(self, seq: int) -> SeqVerdict:
        """Record ``seq``; say whether it is new, fills a gap, or was seen (or given up)."""
        if seq > self.highest:
            lo = self.highest + 1
            if seq - lo > self.max_gap:
                self.abandoned += seq - self.max_gap - lo
                lo = seq - self.max_gap
            if lo <= seq - 1:
                self._gaps.append([lo, seq - 1])
                self._trim()
            self.highest = seq
            return SeqVerdict.NEW
        gaps = self._gaps
        # binary search for the gap holding seq
        a, b = 0, len(gaps)
        while a < b:
            m = (a + b) // 2
            if gaps[m][1] < seq:
                a = m + 1
            else:
                b = m
        if a == len(gaps) or gaps[a][0] > seq:
            return SeqVerdict.DUPLICATE
        lo, hi = gaps[a]
        if lo == hi:
            del gaps[a]
        elif seq == lo:
            gaps[a][0] = seq + 1
        elif seq == hi:
            gaps[a][1] = seq - 1
        else:
            gaps[a][1] = seq - 1
            gaps.insert(a + 1, [seq + 1, hi])
            self._trim()
        return SeqVerdict.FILL

    def _trim(self) -> None:
        while len(self._gaps) > self.max_ranges:
            lo, hi = self._gaps.pop(0)
            self.abandoned += hi - lo + 1

    def missing(self) -> list[tuple[int, int]]:
        """The missing seqs as inclusive ranges ``(lo, hi)``, oldest first."""
        return [(lo, hi) for lo, hi in self._gaps]

    def missing_count(self) -> int:
        """How many seqs are missing."""
        return sum(hi - lo + 1 for lo, hi in self._gaps)

    def is_missing(self, seq: int) -> bool:
        """Whether ``seq`` is one of the missing ones."""
        return any(lo <= seq <= hi for lo, hi in self._gaps)

    def give_up(self, ranges: Sequence[tuple[int, int]] | None = None) -> int:
        """Stop waiting for ``ranges`` (all missing when None); returns how many seqs."""
        todo = self.missing() if ranges is None else list(ranges)
        n = sum(self._cut(lo, hi) for lo, hi in todo)
        self.abandoned += n
        return n

    def _cut(self, lo: int, hi: int) -> int:
        kept: list[list[int]] = []
        n = 0
        for a, b in self._gaps:
            if b < lo or a > hi:
                kept.append([a, b])
                continue
            n += min(b, hi) - max(a, lo) + 1
            if a < lo:
                kept.append([a, lo - 1])
            if b > hi:
                kept.append([hi + 1, b])
        self._gaps = kept
        return n
