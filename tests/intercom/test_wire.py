"""The wire format: envelopes round-trip, hostile bodies give WireError only, keys, seq gaps."""

from __future__ import annotations

import contextlib
import dataclasses
import doctest
import math
from typing import Any

import msgpack
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import grammps.intercom.wire as wire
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
from grammps.intercom.wire import (
    MAX_BODY_BYTES,
    SCHEMA_VERSION,
    Envelope,
    GapTracker,
    SeqVerdict,
    WireError,
    alive_key,
    check_mission_id,
    check_name,
    check_topic,
    check_topic_message,
    decode,
    encode,
    history_key,
    message_fields,
    optional_fields,
    parse_key,
    topic_key,
    wire_types,
)

# ----------------------------------------------------------------------------- strategies

names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,20}", fullmatch=True)
coords = st.floats(-1e6, 1e6, allow_nan=False)
sizes = st.floats(0.0, 1e3, allow_nan=False)
times = st.floats(0.0, 1e7, allow_nan=False)
cell_index = st.integers(0, 2**31 - 1)


@st.composite
def map_updates(draw: st.DrawFn) -> MapUpdate:
    cells = draw(st.lists(st.lists(cell_index, min_size=2, max_size=2), max_size=30))
    obstacle = draw(st.lists(st.booleans(), min_size=len(cells), max_size=len(cells)))
    return MapUpdate(draw(names), draw(times), cells=cells, obstacle=obstacle)


#: free-form plain data as node events and reports carry it
plain_data = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**63), 2**64 - 1),
        st.floats(-1e300, 1e300, allow_nan=False),
        st.text(max_size=30),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=15,
)
plain_maps = st.dictionaries(st.text(max_size=8), plain_data, max_size=5)


@st.composite
def mission_states(draw: st.DrawFn) -> MissionState:
    visit = st.tuples(names, names, times).map(list)
    failed = draw(st.lists(names, max_size=4))
    return MissionState(
        draw(names),
        draw(times),
        term=draw(st.integers(0, 2**63 - 1)),
        revision=draw(st.integers(0, 2**63 - 1)),
        leader=draw(names),
        start=draw(times),
        scale=draw(st.floats(1e-6, 1e6)),
        mission=draw(st.text(max_size=300)),
        visits=draw(st.lists(visit, max_size=5)),
        failed=failed,
        failed_times=draw(st.lists(times, min_size=len(failed), max_size=len(failed))),
        plan=draw(st.dictionaries(names, st.lists(names, max_size=4), max_size=4)),
        assigned=draw(st.dictionaries(names, st.one_of(st.none(), names), max_size=4)),
        holding=draw(st.dictionaries(names, names, max_size=4)),
        acked=draw(st.lists(visit, max_size=5)),
        leaders=draw(st.lists(st.tuples(names, times).map(list), max_size=3)),
        status=draw(st.sampled_from(["starting", "running", "complete", "incomplete"])),
        end_time=draw(st.one_of(st.none(), times)),
        unreachable=draw(st.lists(names, max_size=3)),
        replans=draw(st.integers(0, 1000)),
        mission_since=draw(st.one_of(st.just(0.0), times)),
        mission_from=draw(st.integers(0, 5)),
        added_goals=draw(st.dictionaries(names, st.tuples(coords, coords).map(list), max_size=3)),
        scheduled=draw(st.integers(0, 3)),
        remaining=draw(st.text(max_size=100)),
        cost=draw(st.one_of(st.none(), st.floats(0.0, 1e9))),
    )


@st.composite
def path_costs(draw: st.DrawFn) -> PathCosts:
    """A path-cost table of consistent shape."""
    robots = draw(st.lists(names, max_size=4))
    goals = draw(st.lists(names, max_size=4))
    hosted = draw(st.lists(names, max_size=3))
    cost = st.one_of(st.none(), sizes)
    return PathCosts(
        draw(names),
        draw(times),
        version=draw(st.integers(0, 1000)),
        robots=robots,
        goals=goals,
        hosted=hosted,
        robot_costs=[
            draw(st.lists(cost, min_size=len(robots), max_size=len(robots))) for _ in hosted
        ],
        goal_costs=[draw(st.lists(cost, min_size=len(goals), max_size=len(goals))) for _ in hosted],
    )


def _aside() -> dict[str, st.SearchStrategy[Any]]:
    """``aside`` when :class:`Assignment` has it (added while the wire format was written)."""
    if "aside" not in {f.name for f in dataclasses.fields(Assignment)}:
        return {}
    return {"aside": st.one_of(st.none(), st.lists(coords, min_size=2, max_size=2))}


def _message_strategies() -> dict[str, st.SearchStrategy[Message]]:
    point = st.lists(coords, min_size=2, max_size=2)
    return {
        "map_update": map_updates(),
        "clear_footprint": st.builds(
            ClearFootprint,
            names,
            times,
            polygon=st.lists(point, min_size=3, max_size=8),
        ),
        "pose": st.builds(
            Pose,
            names,
            times,
            x=coords,
            y=coords,
            heading=coords,
            speed=coords,
            moving=st.booleans(),
            priority=st.integers(-(2**31), 2**31 - 1),
            radius=sizes,
            length=sizes,
            width=sizes,
        ),
        "arc_set": st.builds(
            ArcSet,
            names,
            times,
            arcs=st.lists(st.lists(coords, min_size=3, max_size=3), max_size=20),
        ),
        "votes": st.builds(
            Votes,
            names,
            times,
            robot=names,
            goal=names,
            pose=st.lists(coords, min_size=3, max_size=3),
            votes=st.lists(st.one_of(st.none(), st.floats(-1.0, 1.0)), max_size=20),
        ),
        "assignment": st.builds(
            Assignment,
            names,
            times,
            robot=names,
            goal=st.one_of(st.none(), names),
            route=st.lists(names, max_size=10),
            **_aside(),
        ),
        "goal_arrival": st.builds(GoalArrival, names, times, robot=names, goal=names),
        "part": st.integers(2, 70).flatmap(
            lambda n: st.builds(
                Part,
                names,
                times,
                index=st.integers(0, n - 1),
                count=st.just(n),
                data=st.binary(min_size=1, max_size=64),
            )
        ),
        "operator_request": st.builds(
            OperatorRequest,
            names,
            times,
            request=st.integers(0, 2**63 - 1),
            action=st.sampled_from(["amend", "fail"]),
            mission=st.text(max_size=200),
            goals=st.dictionaries(names, point, max_size=3),
            robot=st.one_of(st.none(), names),
        ),
        "robot_status": st.builds(
            RobotStatus, names, times, robot=names, state=st.sampled_from(["ok", "failed"])
        ),
        "mission_state": mission_states(),
        "path_costs": path_costs(),
        "node_event": st.builds(NodeEvent, names, times, event=names, data=plain_maps),
        "node_report": st.builds(
            NodeReport,
            names,
            times,
            robot=names,
            exit=st.integers(0, 255),
            state=st.text(max_size=20),
            pose=st.lists(coords, max_size=3),
            distance=sizes,
            collisions=st.integers(0, 100),
            too_close=st.integers(0, 100),
            min_gap=st.one_of(st.none(), coords),
            stats=plain_maps,
        ),
    }


MESSAGES = _message_strategies()
any_message = st.one_of(*MESSAGES.values())
seqs = st.integers(1, 2**63 - 1)
runs = st.integers(0, 2**63 - 1)
stamps = st.one_of(st.none(), st.floats(0.0, 1e10, allow_nan=False))

#: any msgpack value (what a hostile peer can send)
plain = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**63), 2**64 - 1),
        st.floats(),
        st.text(max_size=30),
        st.binary(max_size=10),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.dictionaries(
            st.one_of(st.text(max_size=8), st.integers(-(2**63), 2**64 - 1)), inner, max_size=5
        ),
    ),
    max_leaves=20,
)


def _all_subclasses(cls: type[Message]) -> set[type[Message]]:
    out: set[type[Message]] = set()
    for sub in cls.__subclasses__():
        out |= {sub} | _all_subclasses(sub)
    return out


def _expect(code: str, body: bytes | dict[str, Any]) -> WireError:
    raw = body if isinstance(body, bytes) else msgpack.packb(body)
    with pytest.raises(WireError) as info:
        decode(raw)
    assert info.value.code == code, info.value.reason
    return info.value


def _pose_map(**changes: Any) -> dict[str, Any]:
    body = msgpack.unpackb(encode(Pose("R1", 1.0, x=2.0, radius=0.5), seq=1, stamp=5.0))
    body.update(changes)
    return dict(body)


# ----------------------------------------------------------------------------- round trips


def test_doctests() -> None:
    assert doctest.testmod(wire).failed == 0


def test_every_message_type_has_a_schema_with_its_fields() -> None:
    types = wire_types()
    classes = {c for c in _all_subclasses(Message) if c.__module__.endswith("messages")}
    assert {c.type_name for c in classes} == set(types) == set(MESSAGES)
    for name, cls in types.items():
        own = {f.name for f in dataclasses.fields(cls)} - {"sender", "time"}
        assert set(message_fields(name)) == own
        assert not own & set(wire.ENVELOPE_FIELDS)


@pytest.mark.parametrize("kind", sorted(MESSAGES))
@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_round_trip(kind: str, data: st.DataObject) -> None:
    message = data.draw(MESSAGES[kind])
    seq, run, stamp = data.draw(seqs), data.draw(runs), data.draw(stamps)
    body = encode(message, seq=seq, run=run, stamp=stamp)
    env = decode(body)
    assert env == Envelope(message, seq, run, stamp)
    assert env.sender == message.sender and env.type == kind
    # the envelope comes first, in order, then the fields
    keys = list(msgpack.unpackb(body))
    assert keys[:5] == ["v", "type", "sender", "seq", "time"]
    # (the optional ones only when they differ from their defaults)
    optional = optional_fields(kind)
    fields = [
        f for f in message_fields(kind) if f not in optional or getattr(message, f) != optional[f]
    ]
    assert fields and keys[-len(fields) :] == fields


def test_a_state_without_the_optional_fields_reads_with_their_defaults() -> None:
    # what a node of the first version sends (and a state never amended still is)
    st_ = MissionState("R1", 1.0, term=1, revision=2, leader="R1", status="running")
    body = encode(st_, seq=1)
    keys = set(msgpack.unpackb(body))
    assert not keys & {"mission_since", "mission_from", "added_goals", "scheduled"}
    assert decode(body).message == st_
    amended = MissionState(
        "R1", 9.0, term=1, revision=3, leader="R1", status="running", mission="R1(G9)",
        mission_since=8.5, mission_from=2, added_goals={"G9": [3.0, 4.0]}, scheduled=1,
    )  # fmt: skip
    assert decode(encode(amended, seq=2)).message == amended
    raw = msgpack.unpackb(encode(amended, seq=3))
    raw["added_goals"] = {"G9": [3.0, "far"]}
    with pytest.raises(WireError, match="added_goals"):
        decode(msgpack.packb(raw))
    raw["added_goals"], raw["surprise"] = {}, 1
    with pytest.raises(WireError, match="unknown"):
        decode(msgpack.packb(raw))


def test_nan_votes_travel_as_vetoes() -> None:
    v = Votes("base", 1.0, robot="R1", goal="G1", pose=[0, 0, 0], votes=[0.5, math.nan, None])
    assert decode(encode(v, seq=1)).message.votes == [0.5, None, None]  # type: ignore[attr-defined]


def test_numpy_values_are_sent_as_plain_numbers() -> None:
    import numpy as np

    p = Pose("R1", 1.0, x=np.float64(2.5), priority=np.int64(3), moving=np.bool_(True))  # type: ignore[arg-type]
    got = decode(encode(p, seq=1)).message
    assert got == Pose("R1", 1.0, x=2.5, priority=3, moving=True)


@pytest.mark.parametrize(
    "message",
    [
        Pose("R1", 1.0, x=math.nan),
        Pose("R1", 1.0, x=math.inf),
        Pose("R 1", 1.0),
        Pose("R1", -1.0),
        Votes("base", 1.0, robot="R1", goal="G1", pose=[0, 0], votes=[]),
        MapUpdate("R1", 1.0, cells=[[1, 2]], obstacle=[]),
        RobotStatus("R1", 1.0, robot="R1", state="sick"),
    ],
)
def test_encode_refuses_what_receivers_would_drop(message: Message) -> None:
    with pytest.raises(WireError):
        encode(message, seq=1)


def test_encode_refuses_bad_seq_and_oversized_bodies() -> None:
    for seq in (0, -1, 2**63):
        with pytest.raises(WireError):
            encode(GoalArrival("R1", 1.0, robot="R1", goal="G1"), seq=seq)
    cells = [[i, i] for i in range(100_000)]
    big = MapUpdate("R1", 1.0, cells=cells, obstacle=[True] * len(cells))
    with pytest.raises(WireError) as info:
        encode(big, seq=1, max_bytes=100_000)
    assert info.value.code == "size"


# ----------------------------------------------------------------------------- hostile bodies


@settings(max_examples=400)
@given(st.binary(max_size=200))
def test_random_bytes_give_wire_error_only(body: bytes) -> None:
    try:
        decode(body)
    except WireError as exc:
        assert exc.code in wire.WIRE_ERROR_CODES


@settings(max_examples=300)
@given(plain)
def test_random_msgpack_values_give_wire_error_only(value: Any) -> None:
    body = msgpack.packb(value, use_bin_type=True)
    with pytest.raises(WireError):
        decode(body)


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(any_message, st.data())
def test_mutated_fields_give_wire_error_or_a_valid_message(message: Message, data: Any) -> None:
    body = msgpack.unpackb(encode(message, seq=1), strict_map_key=False)
    key = data.draw(st.sampled_from([*body, "extra"]))
    value = data.draw(plain)
    if data.draw(st.booleans()) and key in body:
        del body[key]
    else:
        body[key] = value
    raw = msgpack.packb(body, use_bin_type=True)
    try:
        env = decode(raw)
    except WireError as exc:
        assert exc.code in wire.WIRE_ERROR_CODES
    else:  # the random value happened to be valid: it must then encode to the same map
        assert msgpack.unpackb(encode(env.message, seq=env.seq, run=env.run, stamp=env.stamp)) == (
            msgpack.unpackb(raw)
        )


@settings(max_examples=100)
@given(any_message, st.integers(0, 400), st.binary(min_size=1, max_size=4))
def test_truncated_and_spliced_bodies_give_wire_error_only(
    message: Message, cut: int, junk: bytes
) -> None:
    body = encode(message, seq=7)
    for bad in (body[: cut % len(body)], body + junk, junk + body):
        with contextlib.suppress(WireError):  # any other exception fails the test
            decode(bad)


@pytest.mark.parametrize("v", [0, 2, -1, "1", 1.0, True, None, 2**64 - 1])
def test_wrong_version(v: object) -> None:
    _expect("version", _pose_map(v=v))


@pytest.mark.parametrize("kind", ["posture", "", 3, None, "Pose", "message"])
def test_unknown_type(kind: object) -> None:
    _expect("type", _pose_map(type=kind))


def test_huge_bodies_are_refused_before_unpacking() -> None:
    _expect("size", b"\x00" * (MAX_BODY_BYTES + 1))
    cells = [[i, i] for i in range(MAX_BODY_BYTES // 4)]
    body = msgpack.packb(_pose_map(type="map_update", cells=cells, obstacle=[True] * len(cells)))
    assert len(body) > MAX_BODY_BYTES
    _expect("size", body)
    with pytest.raises(WireError):
        decode(encode(GoalArrival("R1", 1, robot="R1", goal="G"), seq=1), max_bytes=10)


@pytest.mark.parametrize(
    "changes",
    [
        {"x": math.nan},
        {"x": math.inf},
        {"y": -math.inf},
        {"x": 1e300},
        {"x": "1.0"},
        {"x": None},
        {"x": True},
        {"x": [1.0]},
        {"moving": 1},
        {"moving": "true"},
        {"priority": 1.5},
        {"priority": True},
        {"priority": 2**40},
        {"radius": -0.1},
        {"heading": math.nan},
    ],
)
def test_bad_pose_fields(changes: dict[str, Any]) -> None:
    _expect("schema", _pose_map(**changes))


@pytest.mark.parametrize(
    "changes",
    [
        {"seq": 0},
        {"seq": -5},
        {"seq": 2**64 - 1},
        {"seq": 1.0},
        {"seq": True},
        {"time": math.nan},
        {"time": -1.0},
        {"time": math.inf},
        {"sender": "R*"},
        {"sender": "a/b"},
        {"sender": ""},
        {"sender": "x" * 65},
        {"sender": 5},
        {"run": -1},
        {"run": "3"},
        {"stamp": math.nan},
        {"stamp": "now"},
        {"extra": 1},
        {"stamp": 1.0, "run": 1, "other": 2},
    ],
)
def test_bad_envelopes(changes: dict[str, Any]) -> None:
    _expect("envelope", _pose_map(**changes))


def test_missing_fields() -> None:
    for key in ("v", "type", "sender", "seq", "time", "x", "width"):
        body = _pose_map()
        del body[key]
        err = _expect("envelope", body)
        assert key in err.detail


@pytest.mark.parametrize(
    "body",
    [
        b"\xc1",  # never used
        b"\x92\x01",  # truncated
        msgpack.packb([1, 2, 3]),
        msgpack.packb("pose"),
        msgpack.packb(None),
        msgpack.packb({1: 2}),
        msgpack.packb({"v": b"\x01"}, use_bin_type=True),
        msgpack.packb({"v": msgpack.ExtType(1, b"x")}),
        b"\x91" * 5000 + b"\x00",  # deep nesting
        msgpack.packb({"v": 1}) + b"\x00",  # trailing data
        b"\x81\xa1v\xa2\xff\xfe",  # invalid UTF-8
    ],
)
def test_malformed_bodies(body: bytes) -> None:
    with pytest.raises(WireError) as info:
        decode(body)
    assert info.value.code in ("msgpack", "envelope")


def test_non_bytes_body() -> None:
    with pytest.raises(WireError):
        decode("text")  # type: ignore[arg-type]


def test_errors_name_the_sender_when_known() -> None:
    err = _expect("schema", _pose_map(x=math.nan))
    assert err.sender == "R1" and "x" in err.reason
    assert _expect("schema", _pose_map(sender="R7", x="no")).sender == "R7"
    assert _expect("envelope", _pose_map(sender="R*")).sender is None


@pytest.mark.parametrize(
    "changes",
    [
        {"votes": [1.5]},
        {"votes": [math.nan]},
        {"votes": ["x"]},
        {"pose": [0.0, 0.0]},
        {"robot": "R-1"},
        {"goal": None},
    ],
)
def test_bad_votes(changes: dict[str, Any]) -> None:
    v = Votes("base", 1.0, robot="R1", goal="G1", pose=[0, 0, 0], votes=[0.1])
    body = msgpack.unpackb(encode(v, seq=1))
    body.update(changes)
    _expect("schema", body)


@pytest.mark.parametrize(
    "changes",
    [
        {"cells": [[1, 2, 3]], "obstacle": [True]},
        {"cells": [[-1, 2]], "obstacle": [True]},
        {"cells": [[1, 2.0]], "obstacle": [True]},
        {"cells": [[1, True]], "obstacle": [True]},
        {"cells": [[1, 2**31]], "obstacle": [True]},
        {"cells": [[1, 2]], "obstacle": [True, False]},
        {"cells": [[1, 2]], "obstacle": [1]},
        {"cells": {"a": 1}, "obstacle": []},
        {"cells": [1, 2], "obstacle": [True, True]},
    ],
)
def test_bad_map_updates(changes: dict[str, Any]) -> None:
    body = msgpack.unpackb(encode(MapUpdate("R1", 1.0), seq=1))
    body.update(changes)
    _expect("schema", body)


def test_version_constant_is_written() -> None:
    assert msgpack.unpackb(encode(GoalArrival("R1", 0, robot="R1", goal="G"), seq=1))["v"] == (
        SCHEMA_VERSION
    )


# ----------------------------------------------------------------------------- keys


def test_keys_round_trip() -> None:
    assert topic_key("m-1", "votes/R2", "R1") == "grammps/m-1/from/R1/votes/R2"
    assert parse_key("grammps/m-1/from/R1/votes/R2") == wire.ParsedKey(
        "m-1", "topic", topic="votes/R2", robot="R1"
    )
    assert wire.topic_pattern("m", "pose") == "grammps/m/from/*/pose"
    assert alive_key("m", "R1") == "grammps/m/alive/R1"
    assert parse_key(alive_key("m", "R1")) == wire.ParsedKey("m", "alive", robot="R1")
    assert history_key("m", "R1", "map") == "grammps/m/history/R1/map"
    assert parse_key("grammps/m/history/R1/votes/R2") == wire.ParsedKey(
        "m", "history", topic="votes/R2", robot="R1"
    )


HOSTILE = ["", "*", "**", "a*", "$*", "a$b", "#", "a#b", "?", "a?x=1", "a/b", "a b", "é", "\x00"]


@pytest.mark.parametrize("bad", [*HOSTILE, "-x", "x" * 65, 3, None])
def test_bad_mission_ids(bad: object) -> None:
    with pytest.raises(WireError) as info:
        check_mission_id(bad)
    assert info.value.code == "key"
    with pytest.raises(WireError):
        topic_key(bad, "pose", "R1")  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [*HOSTILE, "1R", "R-1", "x" * 65, 3])
def test_bad_robot_names(bad: object) -> None:
    with pytest.raises(WireError):
        check_name(bad)
    with pytest.raises(WireError):
        alive_key("m", bad)  # type: ignore[arg-type]
    with pytest.raises(WireError):
        history_key("m", bad, "map")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "bad",
    [
        *(h for h in HOSTILE if h != "a/b"),
        "alive",
        "alive/R1",
        "history/R1/map",
        "a//b",
        "a/",
        "/a",
        "a/b/c/d/e",
        "a/*",
    ],
)
def test_bad_topics(bad: str) -> None:
    with pytest.raises(WireError):
        check_topic(bad)
    with pytest.raises(WireError):
        topic_key("m", bad, "R1")


@pytest.mark.parametrize(
    "key",
    [
        "grammps/m/**",
        "grammps/*/pose",
        "grammps/m/alive/*",
        "grammps/m/alive/R1/x",
        "grammps/m/history/R1",
        "grammps/m/history/*/map",
        "grammps/m/history/R1/**",
        "other/m/pose",
        "grammps/m",
        "grammps//pose",
        "grammps/m/pose?x=1",
        "grammps/m/$*",
        "grammps/m/pose",
        "grammps/m/from/R1",
        "grammps/m/from/*/pose",
        "grammps/m/from/R1/alive/R1",
    ],
)
def test_parse_key_refuses_wildcards_and_foreign_keys(key: str) -> None:
    with pytest.raises(WireError):
        parse_key(key)


@given(st.text(max_size=40))
def test_parse_key_never_raises_another_error(key: str) -> None:
    try:
        parse_key(key)
    except WireError:
        return
    assert not set(key) & set("*$#? ")


def test_topic_types() -> None:
    check_topic_message("map", MapUpdate("R1", 0))
    check_topic_message("votes/R1", Votes("base", 0, robot="R1"))
    check_topic_message("anything", Pose("R1", 0))  # topics not listed carry any type
    with pytest.raises(WireError):
        check_topic_message("map", Pose("R1", 0))
    with pytest.raises(WireError):
        check_topic_message("votes/R2", Votes("base", 0, robot="R1"))
    with pytest.raises(WireError):
        check_topic_message("status", Assignment("base", 0, robot="R1"))


# ----------------------------------------------------------------------------- gaps


def test_gap_tracker_basics() -> None:
    g = GapTracker()
    assert g.feed(1) is SeqVerdict.NEW and g.missing() == []
    assert g.feed(5) is SeqVerdict.NEW and g.missing() == [(2, 4)]
    assert g.feed(3) is SeqVerdict.FILL and g.missing() == [(2, 2), (4, 4)]
    assert g.feed(3) is SeqVerdict.DUPLICATE
    assert g.feed(1) is SeqVerdict.DUPLICATE
    assert g.missing_count() == 2 and g.is_missing(4) and not g.is_missing(3)
    assert g.give_up([(4, 10)]) == 1 and g.missing() == [(2, 2)]
    assert g.feed(4) is SeqVerdict.DUPLICATE  # given up
    assert g.give_up() == 1 and g.missing() == [] and g.abandoned == 2


def test_gap_tracker_late_start_misses_the_first() -> None:
    g = GapTracker()
    g.feed(4)
    assert g.missing() == [(1, 3)]
    assert GapTracker(first=4).feed(4) is SeqVerdict.NEW


def test_gap_tracker_bounds() -> None:
    g = GapTracker(max_gap=10)
    g.feed(1_000_000)
    assert g.missing() == [(999_990, 999_999)] and g.abandoned == 999_989
    g = GapTracker(max_ranges=3)
    for s in range(2, 20, 2):
        g.feed(s)
    assert g.missing() == [(13, 13), (15, 15), (17, 17)]
    with pytest.raises(ValueError):
        GapTracker(first=0)


@settings(max_examples=200)
@given(st.lists(st.integers(1, 60), max_size=80))
def test_gap_tracker_against_a_set(feed: list[int]) -> None:
    g = GapTracker()
    seen: set[int] = set()
    for s in feed:
        top = max(seen, default=0)
        want = (
            SeqVerdict.DUPLICATE if s in seen else (SeqVerdict.NEW if s > top else SeqVerdict.FILL)
        )
        assert g.feed(s) is want
        seen.add(s)
        missing = [s for s in range(1, max(seen) + 1) if s not in seen]
        got = [s for lo, hi in g.missing() for s in range(lo, hi + 1)]
        assert got == missing
