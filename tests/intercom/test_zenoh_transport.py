"""The Zenoh transport on loopback: the Transport protocol's semantics, hostile bodies, missions
apart, liveliness, and re-requests of lost reliable messages.

One listening transport (``hub``) per module; the others connect to it over
``tcp/127.0.0.1:<free port>``. Tests use topics and sender names of their own, so they share the
sessions without seeing each other's messages. Every wait is bounded.
"""

from __future__ import annotations

import json
import logging
import math
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import msgpack
import pytest
import zenoh
from _zenoh_net import free_port as _free_port
from _zenoh_net import link, publish_until_heard, pump, received, settle

from grammps.errors import InputError
from grammps.intercom.messages import GoalArrival, MapUpdate, Message, Pose
from grammps.intercom.transport import Transport
from grammps.intercom.wire import WireError, encode, topic_key
from grammps.intercom.zenoh_transport import (
    TransportConfigError,
    TransportError,
    ZenohParams,
    ZenohTransport,
    link_lease_ms,
    zenoh_config,
)

MISSION = "test-m1"
FAST = {
    "reorder_timeout": 0.3,
    "request_interval": 0.05,
    "request_attempts": 3,
    "request_timeout": 1.0,
}


def _listening(mission: str = MISSION) -> tuple[ZenohTransport, str]:
    """A transport listening on a free port (retried: another process may take the port)."""
    for _ in range(10):
        ep = f"tcp/127.0.0.1:{_free_port()}"
        t = ZenohTransport(ZenohParams(mission, listen=(ep,), **FAST))  # type: ignore[arg-type]
        try:
            t.setup()
        except TransportError:
            continue
        return t, ep
    raise RuntimeError("no free port")


def _connected(ep: str, mission: str = MISSION, **kw: object) -> ZenohTransport:
    t = ZenohTransport(ZenohParams(mission, connect=(ep,), **{**FAST, **kw}))  # type: ignore[arg-type]
    t.setup()
    return t


@dataclass
class Net:
    hub: ZenohTransport
    peer: ZenohTransport
    endpoint: str
    raw: zenoh.Session


@pytest.fixture(scope="module")
def net() -> Iterator[Net]:
    hub, ep = _listening()
    peer = _connected(ep)
    # another program on Zenoh's ordinary links (its link to the hub falls back to them), free
    # to put anything on the mission's keys, a body of any size included
    raw = zenoh.open(zenoh_config(ZenohParams(MISSION, connect=(ep,), low_latency=False)))
    try:
        yield Net(hub, peer, ep, raw)
    finally:
        raw.close()  # type: ignore[no-untyped-call]
        peer.shutdown()
        hub.shutdown()


def _arrivals(sender: str, n: int, start: int = 0) -> list[GoalArrival]:
    return [GoalArrival(sender, float(i), robot=sender, goal=f"G{i}") for i in range(start, n)]


class RawPublisher:
    """Raw Zenoh puts on ``topic``, each under the key of the sender its body names (the body's
    ``sender`` when it decodes, else ``R_raw``), as a hostile or foreign program would."""

    def __init__(self, session: zenoh.Session, topic: str) -> None:
        self.session, self.topic = session, topic

    def key(self, body: bytes) -> str:
        try:
            data = msgpack.unpackb(body)
        except (ValueError, msgpack.UnpackException):
            data = None
        sender = data.get("sender") if isinstance(data, dict) else None
        return topic_key(MISSION, self.topic, sender if isinstance(sender, str) else "R_raw")

    def put(self, body: bytes, *, sender: str | None = None) -> None:
        key = self.key(body) if sender is None else topic_key(MISSION, self.topic, sender)
        self.session.put(key, body)

    def delete(self) -> None:
        self.session.delete(topic_key(MISSION, self.topic, "R_raw"))


def raw_publisher(net: Net, topic: str) -> RawPublisher:
    """Raw puts on ``topic``, once the hub's subscription is through (raw garbage probes until
    the hub counts one: a publisher's matching status does not say so here)."""
    pub = RawPublisher(net.raw, topic)
    deadline = time.monotonic() + 5
    while received(net.hub.stats(), topic) == 0:
        assert time.monotonic() < deadline, f"the hub never heard on {topic!r}"
        pub.put(b"\xc1probe")
        time.sleep(0.01)
    while True:  # until the probes still on their way are in
        n = received(net.hub.stats(), topic)
        settle(net.hub, seconds=0.1)
        if received(net.hub.stats(), topic) == n:
            return pub


def mine(got: list[Message], sender: str) -> list[Message]:
    return [m for m in got if m.sender == sender]


# ----------------------------------------------------------------------------- protocol


def test_is_a_transport(net: Net) -> None:
    assert isinstance(net.hub, Transport) and isinstance(net.peer, Transport)


def test_every_subscriber_gets_every_message_once_in_order(net: Net) -> None:
    a: list[Message] = []
    b: list[Message] = []
    own: list[Message] = []
    net.peer.subscribe("order", a.append)
    net.peer.subscribe("order", b.append)
    net.hub.subscribe("order", own.append)
    link(net.hub, net.peer, "order")
    sent = _arrivals("R_order", 200)
    for m in sent:
        net.hub.publish("order", m)
    assert mine(own, "R_order") == []  # nothing inside publish, even for the publisher
    assert pump(
        net.hub,
        net.peer,
        until=lambda: len(mine(a, "R_order")) >= 200 and len(mine(own, "R_order")) >= 200,
    )
    settle(net.hub, net.peer, seconds=0.1)
    assert mine(a, "R_order") == sent and mine(b, "R_order") == sent
    assert mine(own, "R_order") == sent
    assert len(a) == len(b)


def test_handlers_may_publish(net: Net) -> None:
    echoed: list[Message] = []

    def echo(m: Message) -> None:
        net.peer.publish("echo_back", GoalArrival("R_echo2", m.time, robot="R_echo2", goal="E"))

    net.hub.subscribe("echo_back", echoed.append)
    link(net.peer, net.hub, "echo_back")
    net.peer.subscribe("echo_out", echo)
    link(net.hub, net.peer, "echo_out")
    net.hub.publish("echo_out", GoalArrival("R_echo", 4000.0, robot="R_echo", goal="G"))
    assert pump(
        net.hub, net.peer, until=lambda: any(m.time == 4000.0 for m in mine(echoed, "R_echo2"))
    )


def test_latest_wins_on_pose_topics(net: Net) -> None:
    got: list[Message] = []
    net.peer.subscribe("pose", got.append)
    link(net.hub, net.peer, "pose", Pose("R_probe", 0.0))
    before = net.peer.stats()
    for i in range(100):
        net.hub.publish("pose", Pose("R_lat", float(i), x=float(i)))

    def all_arrived() -> bool:
        return received(net.peer.stats(), "pose") - received(before, "pose") >= 100

    deadline = time.monotonic() + 5
    while not all_arrived() and time.monotonic() < deadline:  # arrive, but do not deliver
        time.sleep(0.01)
    assert all_arrived()
    pump(net.peer, until=lambda: False, timeout=0.1)
    mine = [m.time for m in got if m.sender == "R_lat"]
    cap = net.peer.params.latest_capacity
    assert mine == [float(i) for i in range(100 - cap, 100)]
    dropped = net.peer.stats()["dropped"].get("latest-wins", 0) - before["dropped"].get(
        "latest-wins", 0
    )
    assert dropped == 100 - cap


def test_a_stale_pose_is_dropped(net: Net) -> None:
    got: list[Message] = []
    net.hub.subscribe("pose", got.append)
    pub = raw_publisher(net, "pose")
    for seq in (5, 3, 6):
        pub.put(encode(Pose("R_stale", float(seq)), seq=seq))
    assert pump(net.hub, until=lambda: [m.time for m in got if m.sender == "R_stale"] == [5, 6])
    assert net.hub.stats()["dropped"].get("stale", 0) >= 1


def test_after_shutdown_nothing_is_sent(net: Net) -> None:
    t = _connected(net.endpoint)
    got: list[Message] = []
    net.hub.subscribe("closing", got.append)
    t.shutdown()
    t.publish("closing", GoalArrival("R_closed", 1.0, robot="R_closed", goal="G"))
    settle(net.hub, seconds=0.2)
    assert got == [] and t.stats()["dropped"]["closed"] == 1 and t.deliver() == 0


# ----------------------------------------------------------------------------- hostile input


def test_garbage_is_dropped_counted_and_logged(net: Net, caplog: pytest.LogCaptureFixture) -> None:
    got: list[Message] = []
    net.hub.subscribe("map", got.append)
    pub = raw_publisher(net, "map")
    before = dict(net.hub.stats()["dropped"])
    good = MapUpdate("R_good", 1.0, cells=[[1, 2]], obstacle=[True])
    nan_pose = Pose("R_bad", 1.0)
    caplog.clear()  # the probes' lines
    with caplog.at_level(logging.WARNING, logger="grammps.intercom.zenoh_transport"):
        pub.put(b"\xc1 not msgpack")
        pub.put(b"\x00" * 2_000_000)
        bad = msgpack.unpackb(
            encode(MapUpdate("R_bad", 1.0, cells=[[1, 2]], obstacle=[True]), seq=1)
        )
        bad["cells"] = [[1, math.nan]]
        pub.put(msgpack.packb(bad))
        pub.put(encode(nan_pose, seq=1))  # a pose on the map topic
        pub.put(encode(good, seq=1))
        assert pump(net.hub, until=lambda: any(m.sender == "R_good" for m in got))
        settle(net.hub, seconds=0.1)
    assert [m for m in got if m.sender in ("R_good", "R_bad")] == [good]
    after = net.hub.stats()["dropped"]

    def more(reason: str) -> int:
        return int(after.get(reason, 0) - before.get(reason, 0))

    assert more("wire:msgpack") == 1 and more("wire:size") == 1 and more("wire:schema") == 2
    lines = [r.getMessage() for r in caplog.records if "dropped a message" in r.getMessage()]
    assert len(lines) == 4
    assert sum("R_bad" in line for line in lines) == 2
    assert all("grammps/test-m1/from/*/map" in line for line in lines)
    # and it keeps working
    net.hub.publish("map", MapUpdate("R_after", 2.0))
    assert pump(net.hub, until=lambda: any(m.sender == "R_after" for m in got))


def test_delete_samples_are_ignored(net: Net) -> None:
    got: list[Message] = []
    net.hub.subscribe("deleted", got.append)
    pub = raw_publisher(net, "deleted")
    pub.delete()
    assert pump(net.hub, until=lambda: net.hub.stats()["dropped"].get("delete", 0) >= 1)
    assert got == []


def test_unsendable_messages_are_counted_not_sent(net: Net) -> None:
    net.hub.publish("pose", Pose("R_nan", 1.0, x=float("nan")))
    assert net.hub.stats()["dropped"]["send:schema"] >= 1
    with pytest.raises(WireError):
        net.hub.publish("pose/*", Pose("R_nan", 1.0))
    with pytest.raises(WireError):
        net.hub.publish("map", Pose("R_nan", 1.0))
    with pytest.raises(WireError):
        net.hub.subscribe("alive/R1", lambda m: None)


def test_two_missions_do_not_see_each_other(net: Net) -> None:
    other = _connected(net.endpoint, mission="test-m2")
    try:
        ours: list[Message] = []
        theirs: list[Message] = []
        net.hub.subscribe("iso", ours.append)
        other.subscribe("iso", theirs.append)
        assert pump(net.hub, other, until=lambda: bool(other.peers()))  # connected
        settle(net.hub, other, seconds=0.3)
        net.hub.publish("iso", GoalArrival("R_m1", 1.0, robot="R_m1", goal="G"))
        other.publish("iso", GoalArrival("R_m2", 1.0, robot="R_m2", goal="G"))
        assert pump(net.hub, other, until=lambda: bool(ours) and bool(theirs))
        settle(net.hub, other, seconds=0.3)
        assert [m.sender for m in ours] == ["R_m1"] and [m.sender for m in theirs] == ["R_m2"]
        # nor answer each other's re-requests
        other.request("R_m1", "iso", 1, 1)
        settle(net.hub, other, seconds=0.3)
        assert [m.sender for m in theirs] == ["R_m2"]
    finally:
        other.shutdown()


# ----------------------------------------------------------------------------- liveliness


def test_a_closed_sessions_token_disappears(net: Net) -> None:
    events: list[tuple[str, str]] = []
    net.hub.watch_alive(
        lambda r: events.append(("appear", r)), lambda r: events.append(("disappear", r))
    )
    robot = ZenohTransport(ZenohParams(MISSION, connect=(net.endpoint,)))
    robot.declare_alive("R_live")  # before setup: declared by setup
    robot.setup()
    try:
        assert pump(net.hub, until=lambda: ("appear", "R_live") in events)
        assert "R_live" in net.hub.alive()
        robot.declare_alive("R_live2")
        assert pump(net.hub, until=lambda: ("appear", "R_live2") in events)
        robot.retract_alive("R_live2")
        assert pump(net.hub, until=lambda: ("disappear", "R_live2") in events)
    finally:
        robot.shutdown()
    assert pump(net.hub, until=lambda: ("disappear", "R_live") in events)
    assert "R_live" not in net.hub.alive()
    assert [e for e in events if e[1] == "R_live"] == [
        ("appear", "R_live"),
        ("disappear", "R_live"),
    ]


def test_a_watcher_sees_tokens_alive_before_it(net: Net) -> None:
    net.hub.declare_alive("R_early")
    seen: list[str] = []
    late = _connected(net.endpoint)
    try:
        late.watch_alive(seen.append, lambda r: None)
        assert pump(late, until=lambda: "R_early" in seen)
    finally:
        late.shutdown()
        net.hub.retract_alive("R_early")


# ----------------------------------------------------------------------------- re-requests


def test_missing_messages_are_asked_for_and_delivered_in_order(net: Net) -> None:
    early = _arrivals("R_q", 5)
    for m in early:  # nobody but the hub hears these: the peer is not subscribed yet
        net.hub.publish("late", m)
    got: list[Message] = []
    net.peer.subscribe("late", got.append)
    before = net.peer.stats()["recovery"]
    # until the subscription is through
    sent = [*early, *publish_until_heard(net.hub, net.peer, "late", got, "R_q", len(early))]
    assert pump(net.peer, until=lambda: len(got) >= len(sent))
    settle(net.peer, seconds=0.1)
    assert got == sent  # 1..5 came from the hub's history, before the later ones
    rec = net.peer.stats()["recovery"]
    assert rec["recovered"] - before["recovered"] >= 5 and rec["requests"] > before["requests"]
    assert net.hub.stats()["recovery"]["answered"] >= 5
    assert ("R_q", "late") not in net.peer.missing()
    # asking again only brings duplicates, which are dropped
    dup = net.peer.stats()["dropped"].get("duplicate", 0)
    net.peer.request("R_q", "late", 1, 3)
    assert pump(net.peer, until=lambda: net.peer.stats()["dropped"].get("duplicate", 0) >= dup + 3)
    assert got == sent


def test_a_gap_nobody_can_fill_holds_back_then_releases_and_delivers_late(net: Net) -> None:
    got: list[Message] = []
    net.hub.subscribe("gap", got.append)
    pub = raw_publisher(net, "gap")
    m = {s: GoalArrival("R_gap", float(s), robot="R_gap", goal="G") for s in range(1, 5)}
    t0 = time.monotonic()
    for s in (1, 3, 4):
        pub.put(encode(m[s], seq=s))
    assert pump(net.hub, until=lambda: ("R_gap", "gap") in net.hub.missing())
    assert net.hub.missing()[("R_gap", "gap")] == [(2, 2)]
    assert got == [m[1]]  # 3 and 4 wait for 2
    assert pump(net.hub, until=lambda: len(got) >= 3)
    assert got == [m[1], m[3], m[4]] and time.monotonic() - t0 >= 0.25  # the reorder timeout
    late = net.hub.stats()["recovery"]["late"]
    pub.put(encode(m[2], seq=2))
    assert pump(net.hub, until=lambda: len(got) >= 4)
    assert got == [m[1], m[3], m[4], m[2]] and net.hub.stats()["recovery"]["late"] == late + 1


def test_a_gap_is_given_up_after_its_requests(net: Net) -> None:
    got: list[Message] = []
    net.hub.subscribe("gap2", got.append)
    pub = raw_publisher(net, "gap2")
    before = net.hub.stats()["recovery"]["given_up"]
    for s in (1, 3):
        pub.put(encode(GoalArrival("R_gap2", s, robot="R_gap2", goal="G"), seq=s))
    key = ("R_gap2", "gap2")
    assert pump(net.hub, until=lambda: key in net.hub.missing())
    t0 = time.monotonic()
    assert pump(net.hub, until=lambda: key not in net.hub.missing())
    assert net.hub.stats()["recovery"]["given_up"] == before + 1
    assert time.monotonic() - t0 > 0.3  # three requests, 0.05 s apart and doubling
    pub.put(encode(GoalArrival("R_gap2", 2, robot="R_gap2", goal="G"), seq=2))
    settle(net.hub, seconds=0.2)
    assert [m.time for m in got] == [1, 3]  # given up: a late copy is a duplicate


def test_a_new_run_restarts_a_senders_numbering(net: Net) -> None:
    got: list[Message] = []
    net.hub.subscribe("runs", got.append)
    pub = raw_publisher(net, "runs")

    def put(run: int, seq: int) -> None:
        msg = GoalArrival("R_run", float(10 * run + seq), robot="R_run", goal="G")
        pub.put(encode(msg, seq=seq, run=run))

    put(5, 1)
    put(5, 2)
    assert pump(net.hub, until=lambda: len(got) >= 2)
    put(9, 1)
    assert pump(net.hub, until=lambda: len(got) >= 3)
    put(5, 3)  # the old run: dropped
    settle(net.hub, seconds=0.2)
    assert [m.time for m in got] == [51, 52, 91]
    assert net.hub.stats()["dropped"].get("old-run", 0) >= 1


def test_a_reply_is_bounded_in_bytes() -> None:
    one = GoalArrival("R_cap", 1.0, robot="R_cap", goal="G1")
    body_size = len(encode(one, seq=1, run=time.time_ns(), stamp=1.0))  # as the holder sends
    for _ in range(10):
        ep = f"tcp/127.0.0.1:{_free_port()}"
        holder = ZenohTransport(ZenohParams(MISSION, listen=(ep,), max_reply_bytes=5 * body_size))
        try:
            holder.setup()
        except TransportError:
            continue
        break
    asker = _connected(ep, reorder_timeout=60.0, request_attempts=0)
    try:
        for m in _arrivals("R_cap", 10):  # nobody hears these
            holder.publish("capped", m)
        got: list[Message] = []
        asker.subscribe("capped", got.append)
        for _ in range(50):  # until the holder's queryable is known
            asker.request("R_cap", "capped", 1, 10)
            if pump(asker, until=lambda: bool(got), timeout=0.1):
                break
        settle(asker, seconds=0.2)
        assert [m.time for m in got] == [0.0, 1.0, 2.0, 3.0, 4.0]  # the oldest first, 5 bodies
    finally:
        asker.shutdown()
        holder.shutdown()


@pytest.mark.parametrize(
    "selector",
    [
        "history/*/late?from=1;to=2",
        "history/R_q/late?from=x;to=2",
        "history/R_q/late?from=5;to=2",
        "history/R_q/late?from=1;to=99999999",
        "history/R_q/late",
    ],
)
def test_bad_history_queries_are_refused(net: Net, selector: str) -> None:
    before = net.hub.stats()["dropped"].get("bad-query", 0)
    replies = list(net.raw.get(f"grammps/{MISSION}/{selector}", timeout=2.0))
    assert replies and all(r.ok is None for r in replies)
    assert net.hub.stats()["dropped"]["bad-query"] > before


def test_a_reply_from_another_sender_is_dropped(net: Net) -> None:
    """A queryable that answers a history query with someone else's message."""
    got: list[Message] = []
    net.hub.subscribe("forged", got.append)

    def forge(query: zenoh.Query) -> None:
        body = encode(GoalArrival("R_forger", 1.0, robot="R_forger", goal="G"), seq=1)
        query.reply(query.key_expr, body)

    q = net.raw.declare_queryable(f"grammps/{MISSION}/history/R_victim/forged", forge)
    try:
        before = net.hub.stats()["dropped"].get("wire:schema", 0)

        def refused() -> bool:
            return bool(net.hub.stats()["dropped"].get("wire:schema", 0) > before)

        for _ in range(30):  # until the queryable is known
            net.hub.request("R_victim", "forged", 1, 1)
            if pump(net.hub, until=refused, timeout=0.1):
                break
        assert refused() and got == []
    finally:
        q.undeclare()  # type: ignore[no-untyped-call]


# ----------------------------------------------------------------------------- set-up, stats


def test_stats_count_messages_bytes_and_latency(net: Net) -> None:
    got: list[Message] = []
    net.peer.subscribe("counted", got.append)
    link(net.hub, net.peer, "counted")
    s0, r0 = net.hub.stats()["sent"]["counted"], net.peer.stats()["received"]["counted"]
    for m in _arrivals("R_count", 10):
        net.hub.publish("counted", m)
    assert pump(net.peer, until=lambda: len(mine(got, "R_count")) >= 10)
    settle(net.peer, seconds=0.05)
    s1, r1 = net.hub.stats()["sent"]["counted"], net.peer.stats()["received"]["counted"]
    assert s1["messages"] - s0["messages"] == r1["messages"] - r0["messages"] == 10
    assert s1["bytes"] - s0["bytes"] == r1["bytes"] - r0["bytes"] > 10 * 40
    lat = net.peer.stats()["latency"]["counted"]
    # bodies recovered by a re-request (a probe lost under load) are received, not sampled
    assert (
        10 <= lat["count"] <= r1["messages"] and 0 <= lat["p50"] <= lat["p99"] <= lat["max"] < 2.0
    )


def test_a_taken_port_is_a_transport_error(net: Net) -> None:
    t = ZenohTransport(ZenohParams(MISSION, listen=(net.endpoint,)))
    with pytest.raises(TransportError, match="cannot open"):
        t.setup()


@pytest.mark.parametrize(
    "kw",
    [
        {"mission": "a/b"},
        {"mission": "m*"},
        {"mission": ""},
        {"listen": ("127.0.0.1:7447",)},
        {"connect": ("tcp/ 127.0.0.1:7447",)},
        {"connect": ["tcp/127.0.0.1:7447"]},
        {"mode": "router-ish"},
        {"lease_ms": 0},
        {"latest_capacity": 0},
        {"reorder_timeout": -1.0},
        {"request_timeout": float("nan")},
        {"latest_topics": ("po*",)},
        {"max_body_bytes": True},
    ],
)
def test_bad_params(kw: dict[str, object]) -> None:
    args: dict[str, object] = {"mission": "m", **kw}
    with pytest.raises(TransportConfigError) as info:
        ZenohParams(**args)  # type: ignore[arg-type]
    assert isinstance(info.value, InputError)


def test_zenoh_config_turns_scouting_off() -> None:
    cfg = zenoh_config(ZenohParams("m", listen=("tcp/127.0.0.1:1",), connect=("tcp/h:2",)))

    def get(key: str) -> object:
        return json.loads(cfg.get_json(key))

    assert get("scouting/multicast/enabled") is False
    assert get("scouting/gossip/enabled") is False
    assert get("listen/endpoints") == ["tcp/127.0.0.1:1"]
    assert get("connect/endpoints") == ["tcp/h:2"]
    assert get("mode") == "peer"


def test_recovered_bodies_are_not_latency_samples(net: Net) -> None:
    """A body recovered by a re-request carries the stamp of its first sending: counted as
    received and recovered, but not as a latency sample (it would read as seconds)."""
    got: list[Message] = []
    early = _arrivals("R_lat", 4)
    for m in early[:3]:
        net.hub.publish("stale_stamps", m)  # nobody hears these: the peer is not subscribed
    time.sleep(0.3)
    net.peer.subscribe("stale_stamps", got.append)
    link(net.hub, net.peer, "stale_stamps")
    net.hub.publish("stale_stamps", early[3])
    assert pump(net.peer, until=lambda: len(mine(got, "R_lat")) >= 4)
    assert net.peer.stats()["recovery"]["recovered"] >= 3
    lat = net.peer.stats()["latency"]["stale_stamps"]
    assert lat["max"] < 0.25, lat  # the three recovered ones were sent 0.3 s before


_HOLDER = """
import sys, time
from grammps.intercom.zenoh_transport import ZenohParams, ZenohTransport
t = ZenohTransport(ZenohParams(sys.argv[1], connect=(sys.argv[2],), lease_ms=int(sys.argv[3])))
t.declare_alive("R_hung")
t.setup()
print("up", flush=True)
while True:
    time.sleep(1)
"""


def test_zenoh_link_lease_leaves_a_margin_within_the_lease() -> None:
    cfg = zenoh_config(ZenohParams("m", lease_ms=1000))
    lease = json.loads(cfg.get_json("transport/link/tx/lease"))
    assert lease == link_lease_ms(1000) < 1000
    assert json.loads(cfg.get_json("transport/link/tx/keep_alive")) >= 4


def test_a_hung_process_token_drop_arrives_within_the_lease() -> None:
    """A process stopped (SIGSTOP) is seen gone, at arrival on Zenoh's thread, within its
    lease (several stops at different phases of the keep-alives)."""
    lease_ms = 600
    hub, ep = _listening("test-hang")
    gone: list[str] = []
    hub.watch_alive(lambda r: None, gone.append)
    took = []
    try:
        for i in range(4):
            gone.clear()
            proc = subprocess.Popen(
                [sys.executable, "-c", _HOLDER, "test-hang", ep, str(lease_ms)],
                stdout=subprocess.PIPE,
            )
            try:
                assert proc.stdout is not None and proc.stdout.readline().strip() == b"up"
                assert pump(hub, until=lambda: "R_hung" in hub.alive(), timeout=10)
                time.sleep(0.05 + 0.07 * i)  # a different phase of the keep-alives each time
                stopped = time.time()
                proc.send_signal(signal.SIGSTOP)
                assert pump(hub, until=lambda: gone == ["R_hung"], timeout=5 * lease_ms / 1000)
                at = hub.changed_at("R_hung")
                assert at is not None
                took.append(at - stopped)
            finally:
                proc.send_signal(signal.SIGCONT)
                proc.kill()
                proc.wait()
    finally:
        hub.shutdown()
    assert max(took) <= lease_ms / 1000, took
    assert min(took) >= 0.5 * link_lease_ms(lease_ms) / 1000, took  # not seen before the lease


def test_latency_is_stamped_on_arrival_before_the_checks(
    net: Net, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The latency is the link's: sender's stamp to arrival in the receiving process, taken
    before the body is decoded and checked (a slow check is the receiver's work, not the
    link's)."""
    import grammps.intercom.zenoh_transport as zt

    real = zt.decode

    def slow_decode(*args: Any, **kw: Any) -> Any:
        time.sleep(0.05)
        return real(*args, **kw)

    got: list[Message] = []
    net.peer.subscribe("slow_checks", got.append)
    link(net.hub, net.peer, "slow_checks")
    monkeypatch.setattr(zt, "decode", slow_decode)
    for m in _arrivals("R_slow", 3):
        net.hub.publish("slow_checks", m)
        time.sleep(0.1)  # one at a time: each waits for no other's checks
    assert pump(net.peer, until=lambda: len(mine(got, "R_slow")) >= 3)
    lat = net.peer.stats()["latency"]["slow_checks"]
    assert lat["count"] >= 3
    assert lat["p50"] < 0.05, lat  # it was >= 0.05 with the stamp after the checks


def test_a_body_under_another_senders_key_is_dropped(net: Net) -> None:
    """The key names its sender (so access control can hold each robot to its own keys): a
    body whose envelope names another sender is dropped, and counted."""
    got: list[Message] = []
    net.hub.subscribe("forged_key", got.append)
    pub = raw_publisher(net, "forged_key")
    before = net.hub.stats()["dropped"].get("wire:key", 0)
    forged = GoalArrival("R_victim2", 1.0, robot="R_victim2", goal="G")
    pub.put(encode(forged, seq=1), sender="R_thief")
    honest = GoalArrival("R_thief", 2.0, robot="R_thief", goal="G")
    pub.put(encode(honest, seq=1), sender="R_thief")
    assert pump(net.hub, until=lambda: bool(mine(got, "R_thief")))
    settle(net.hub, seconds=0.1)
    assert mine(got, "R_victim2") == [] and mine(got, "R_thief") == [honest]
    assert net.hub.stats()["dropped"]["wire:key"] == before + 1
