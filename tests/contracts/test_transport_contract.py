"""The Transport contract, run against every shipped transport.

In process (plain and through JSON text) and Zenoh on loopback (two sessions of one mission,
``tcp/127.0.0.1``, every wait bounded). A :class:`Link` hides how long a network takes: it
delivers until what the test waits for has come (or a timeout), and first makes sure a new
subscription is through (Zenoh drops what is published before the subscriber is known). The
semantics checked are the protocol's: each subscriber gets each message once, in publication
order per publisher, only inside ``deliver()``; a handler may publish; nothing is sent after
``shutdown()``; what arrives equals what was sent.
"""

from __future__ import annotations

import itertools
import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import pytest

from grammps.intercom.messages import GoalArrival, MapUpdate, Message, RobotStatus
from grammps.intercom.transport import InProcessTransport, Transport
from grammps.sim import parts

_ids = itertools.count()


@dataclass
class Link:
    """A publishing and a subscribing transport (the same one in process)."""

    pub: Transport
    sub: Transport
    network: bool = False
    closers: list[Callable[[], None]] = field(default_factory=list)

    def pump(self, until: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Deliver on both until ``until()`` holds (or ``timeout`` seconds)."""
        deadline = time.monotonic() + timeout
        while True:
            self.pub.deliver()
            if self.sub is not self.pub:
                self.sub.deliver()
            if until():
                return True
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)

    def through(self, topic: str, src: Transport | None = None) -> None:
        """Wait until a subscription to ``topic`` at the other end is known to ``src``."""
        if not self.network:
            return
        src = src or self.pub
        dst = self.sub if src is self.pub else self.pub
        heard: list[Message] = []
        dst.subscribe(topic, heard.append)
        for i in range(300):
            probe: Message = (
                MapUpdate("R_probe", float(i), cells=[[0, 0]], obstacle=[False])
                if topic == "map"
                else GoalArrival("R_probe", float(i), robot="R_probe", goal="probe")
            )
            src.publish(topic, probe)
            if self.pump(lambda: bool(heard), timeout=0.02):
                self.pump(lambda: False, timeout=0.05)  # probes still on their way
                return
        raise AssertionError(f"the subscription to {topic!r} never got through")


def _in_process(serialize: bool) -> Callable[[], Link]:
    def make() -> Link:
        t = InProcessTransport(serialize=serialize)
        t.setup()
        return Link(t, t)

    return make


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _zenoh() -> Link:
    zt = pytest.importorskip("grammps.intercom.zenoh_transport")
    mission = f"contract-{next(_ids)}"
    for _ in range(10):
        ep = f"tcp/127.0.0.1:{_free_port()}"
        hub = zt.ZenohTransport(zt.ZenohParams(mission, listen=(ep,)))
        try:
            hub.setup()
        except zt.TransportError:
            continue
        peer = zt.ZenohTransport(zt.ZenohParams(mission, connect=(ep,)))
        peer.setup()
        return Link(hub, peer, network=True, closers=[peer.shutdown, hub.shutdown])
    raise RuntimeError("no free port")


#: every shipped transport (the scenario's names, and Zenoh)
LINKS: dict[str, Callable[[], Link]] = {
    "in-process": _in_process(False),
    "serialized": _in_process(True),
    "zenoh": _zenoh,
}


@pytest.fixture(params=sorted(LINKS))
def link(request: pytest.FixtureRequest) -> Iterator[Link]:
    lk = LINKS[request.param]()
    try:
        yield lk
    finally:
        for close in lk.closers:
            close()


def _arrivals(sender: str, n: int) -> list[Message]:
    return [GoalArrival(sender, float(i), robot=sender, goal=f"G{i}") for i in range(n)]


def mine(got: list[Message], sender: str) -> list[Message]:
    return [m for m in got if m.sender == sender]


def test_every_scenario_transport_is_checked() -> None:
    assert set(parts.TRANSPORTS) <= set(LINKS)


def test_is_a_transport(link: Link) -> None:
    assert isinstance(link.pub, Transport) and isinstance(link.sub, Transport)


def test_every_subscriber_gets_every_message_once_in_order(link: Link) -> None:
    a: list[Message] = []
    b: list[Message] = []
    link.sub.subscribe("status", a.append)
    link.sub.subscribe("status", b.append)
    link.through("status")
    sent = [*_arrivals("R1", 50), RobotStatus("R1", 99.0, robot="R1", state="failed")]
    for m in sent:
        link.pub.publish("status", m)
    assert mine(a, "R1") == []  # nothing inside publish
    assert link.pump(lambda: len(mine(a, "R1")) >= len(sent) and len(mine(b, "R1")) >= len(sent))
    link.pump(lambda: False, timeout=0.1 if link.network else 0.0)  # nothing more comes
    assert mine(a, "R1") == sent and mine(b, "R1") == sent


def test_order_is_per_publisher_and_topics_stay_apart(link: Link) -> None:
    status: list[Message] = []
    maps: list[Message] = []
    link.sub.subscribe("status", status.append)
    link.sub.subscribe("map", maps.append)
    link.through("status")
    link.through("map")
    upd = [MapUpdate("R2", float(i), cells=[[i, 1]], obstacle=[True]) for i in range(10)]
    arr = _arrivals("R2", 10)
    for u, g in zip(upd, arr, strict=True):
        link.pub.publish("map", u)
        link.pub.publish("status", g)
    assert link.pump(lambda: len(mine(maps, "R2")) >= 10 and len(mine(status, "R2")) >= 10)
    assert mine(maps, "R2") == upd and mine(status, "R2") == arr


def test_handlers_may_publish(link: Link) -> None:
    echoed: list[Message] = []

    def echo(m: Message) -> None:
        if m.sender == "R3":
            link.sub.publish("map", MapUpdate("R3e", m.time, cells=[[0, 0]], obstacle=[False]))

    link.sub.subscribe("status", echo)
    link.pub.subscribe("map", echoed.append)
    link.through("status")
    link.through("map", src=link.sub)
    link.pub.publish("status", GoalArrival("R3", 7.0, robot="R3", goal="G"))
    assert link.pump(lambda: bool(mine(echoed, "R3e")))
    assert mine(echoed, "R3e")[0].time == 7.0


def test_after_shutdown_nothing_is_sent(link: Link) -> None:
    got: list[Message] = []
    link.sub.subscribe("status", got.append)
    link.through("status")
    link.pub.shutdown()
    link.pub.publish("status", GoalArrival("R4", 1.0, robot="R4", goal="G"))
    if link.sub is not link.pub:
        link.pump(lambda: False, timeout=0.2)
    else:
        link.pub.deliver()
    assert mine(got, "R4") == []
