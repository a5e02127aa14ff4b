"""Bodies larger than one sample over Zenoh's low-latency links: sent as parts, joined again,
re-requested in parts; parts that do not add up are dropped and counted. Loopback only, every
wait bounded."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass

import msgpack
import pytest
import zenoh
from _zenoh_net import free_port, link, publish_until_heard, pump, received

from grammps.intercom.messages import GoalArrival, MapUpdate, Message
from grammps.intercom.wire import encode, topic_key
from grammps.intercom.zenoh_transport import (
    PART_LIMIT,
    TransportConfigError,
    ZenohParams,
    ZenohTransport,
    cut_body,
    zenoh_config,
)

MISSION = "test-parts"
FAST = {"reorder_timeout": 0.3, "request_interval": 0.05, "request_attempts": 3}


@dataclass
class Pair:
    hub: ZenohTransport
    peer: ZenohTransport
    raw: zenoh.Session  # another program on Zenoh's ordinary links


@pytest.fixture(scope="module")
def pair() -> Iterator[Pair]:
    ep = f"tcp/127.0.0.1:{free_port()}"
    hub = ZenohTransport(ZenohParams(MISSION, listen=(ep,), max_assemblies=4, **FAST))  # type: ignore[arg-type]
    hub.setup()
    peer = ZenohTransport(ZenohParams(MISSION, connect=(ep,), **FAST))  # type: ignore[arg-type]
    peer.setup()
    raw = zenoh.open(zenoh_config(ZenohParams(MISSION, connect=(ep,), low_latency=False)))
    try:
        yield Pair(hub, peer, raw)
    finally:
        raw.close()  # type: ignore[no-untyped-call]
        peer.shutdown()
        hub.shutdown()


def _big(sender: str, n: int = 30_000) -> MapUpdate:
    """A map update of about 4.4 bytes a cell: 30,000 cells are ~130 KB, four parts."""
    cells = [[i // 200, i % 200] for i in range(n)]
    return MapUpdate(sender, 1.0, cells=cells, obstacle=[i % 3 == 0 for i in range(n)])


def test_a_low_latency_link_loses_a_sample_larger_than_a_batch() -> None:
    """Why parts exist: Zenoh's low-latency links carry no sample over one batch (~48 KB); the
    link then carries nothing more either, so a transport must never put one."""
    ep = f"tcp/127.0.0.1:{free_port()}"
    a = zenoh.open(zenoh_config(ZenohParams(MISSION, listen=(ep,))))
    b = zenoh.open(zenoh_config(ZenohParams(MISSION, connect=(ep,))))
    sizes: list[int] = []
    sub = b.declare_subscriber("probe/**", lambda s: sizes.append(len(s.payload.to_bytes())))
    try:
        pub = a.declare_publisher("probe/x")
        deadline = time.monotonic() + 5
        while not sizes and time.monotonic() < deadline:
            pub.put(b"x" * 100)
            time.sleep(0.02)
        assert sizes, "the two sessions never linked"
        sizes.clear()
        pub.put(b"x" * PART_LIMIT)
        deadline = time.monotonic() + 5
        while not sizes and time.monotonic() < deadline:
            time.sleep(0.01)
        assert sizes == [PART_LIMIT]
        pub.put(b"x" * 100_000)
        time.sleep(0.5)
        assert sizes == [PART_LIMIT]
    finally:
        sub.undeclare()  # type: ignore[no-untyped-call]
        a.close()  # type: ignore[no-untyped-call]
        b.close()  # type: ignore[no-untyped-call]


def test_a_large_body_arrives_whole_and_once(pair: Pair) -> None:
    got: list[Message] = []
    pair.hub.subscribe("bigmap", got.append)
    link(pair.peer, pair.hub, "bigmap")
    before = received(pair.hub.stats(), "bigmap")
    big = _big("R_big")
    size = len(encode(big, seq=1))
    assert size > 2 * pair.peer.params.part_bytes
    pair.peer.publish("bigmap", big)
    assert pump(pair.hub, until=lambda: any(m.sender == "R_big" for m in got))
    pump(pair.hub, until=lambda: False, timeout=0.1)
    assert [m for m in got if m.sender == "R_big"] == [big]
    parts = -(-size // pair.peer.params.part_bytes)
    assert received(pair.hub.stats(), "bigmap") - before == parts  # counted as they came: in parts
    assert pair.hub.stats()["latency"]["bigmap"]["count"] >= 1  # the whole is one sample


def test_a_large_body_missed_is_asked_for_and_comes_incut_body(pair: Pair) -> None:
    early = _big("R_lost", 9_000)
    pair.hub.publish("lostbig", early)  # nobody hears it: the peer is not subscribed yet
    got: list[Message] = []
    pair.peer.subscribe("lostbig", got.append)
    sent = [early, *publish_until_heard(pair.hub, pair.peer, "lostbig", got, "R_lost")]
    assert pump(pair.peer, until=lambda: len(got) >= len(sent))
    pump(pair.peer, until=lambda: False, timeout=0.1)
    # every one once, the big one from the hub's history (first, unless its gap was released
    # before its parts came: a loaded machine)
    assert len(got) == len(sent) and all(got.count(m) == 1 for m in sent)
    assert pair.peer.stats()["recovery"]["recovered"] >= 1


def _dropped(t: ZenohTransport, reason: str) -> int:
    return int(t.stats()["dropped"].get(reason, 0))


def test_parts_that_do_not_add_up_are_dropped(pair: Pair) -> None:
    got: list[Message] = []
    pair.hub.subscribe("forgedparts", got.append)
    key = topic_key(MISSION, "forgedparts", "R_forge")
    # until the hub's subscription is through
    deadline = time.monotonic() + 5
    while received(pair.hub.stats(), "forgedparts") == 0:
        assert time.monotonic() < deadline
        pair.raw.put(key, b"\xc1probe")
        pump(pair.hub, until=lambda: False, timeout=0.02)
    good = encode(GoalArrival("R_forge", 1.0, robot="R_forge", goal="G1"), seq=1)
    bad_part, bad_join = _dropped(pair.hub, "wire:part"), _dropped(pair.hub, "wire:part")
    # two parts of one body disagreeing on how many there are
    p = cut_body(good, 16)
    raw0 = msgpack.unpackb(p[0])
    raw0["count"] = raw0["count"] + 1
    pair.raw.put(key, p[1])
    pair.raw.put(key, msgpack.packb(raw0, use_bin_type=True))
    assert pump(pair.hub, until=lambda: _dropped(pair.hub, "wire:part") > bad_part)
    # parts that join into a body of another seq than they named
    other = encode(GoalArrival("R_forge", 1.0, robot="R_forge", goal="G2"), seq=7)
    for q in cut_body(other, 16):
        raw_q = msgpack.unpackb(q)
        raw_q["seq"] = 8
        pair.raw.put(key, msgpack.packb(raw_q, use_bin_type=True))
    assert pump(pair.hub, until=lambda: _dropped(pair.hub, "wire:part") > bad_join + 1)
    # a part in a part: the joined body may not be a part again
    inner = cut_body(good, 16)[0]
    for q in cut_body(inner, 16):
        pair.raw.put(key, q)
    assert pump(pair.hub, until=lambda: _dropped(pair.hub, "wire:part") > bad_join + 2)
    pump(pair.hub, until=lambda: False, timeout=0.1)
    assert [m for m in got if m.sender == "R_forge"] == []
    # and the same sender's honest parts still get through
    for q in cut_body(encode(GoalArrival("R_forge", 2.0, robot="R_forge", goal="G3"), seq=9), 16):
        pair.raw.put(key, q)
    assert pump(pair.hub, until=lambda: [m.sender for m in got] == ["R_forge"])


def test_unfinished_bodies_are_evicted_oldest_first(pair: Pair) -> None:
    key = topic_key(MISSION, "unfinished", "R_half")
    got: list[Message] = []
    pair.hub.subscribe("unfinished", got.append)
    deadline = time.monotonic() + 5
    while received(pair.hub.stats(), "unfinished") == 0:
        assert time.monotonic() < deadline
        pair.raw.put(key, b"\xc1probe")
        pump(pair.hub, until=lambda: False, timeout=0.02)
    before = _dropped(pair.hub, "part-evicted")
    cap = pair.hub.params.max_assemblies
    for seq in range(1, cap + 3):  # the first part of each: none is ever whole
        body = encode(GoalArrival("R_half", 1.0, robot="R_half", goal="G"), seq=seq)
        pair.raw.put(key, cut_body(body, 16)[0])
    assert pump(pair.hub, until=lambda: _dropped(pair.hub, "part-evicted") - before >= 2)
    assert got == []


@pytest.mark.parametrize(
    "kw", [{"part_bytes": 100}, {"part_bytes": PART_LIMIT + 1}, {"max_assemblies": 0},
           {"low_latency": "yes"}]
)  # fmt: skip
def test_bad_part_params(kw: dict[str, object]) -> None:
    with pytest.raises(TransportConfigError):
        ZenohParams(MISSION, **kw)  # type: ignore[arg-type]


def test_zenoh_config_has_low_latency_links_unless_turned_off() -> None:
    on = zenoh_config(ZenohParams(MISSION))
    assert json.loads(on.get_json("transport/unicast/lowlatency")) is True
    assert json.loads(on.get_json("transport/unicast/qos/enabled")) is False
    off = zenoh_config(ZenohParams(MISSION, low_latency=False))
    assert json.loads(off.get_json("transport/unicast/lowlatency")) is False
