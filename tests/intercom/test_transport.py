"""Tests of the transport protocol, run against every in-tree implementation."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from grammps.intercom.messages import GoalArrival, Message, Pose
from grammps.intercom.transport import InProcessTransport, Transport

IMPLEMENTATIONS: dict[str, Callable[[], Transport]] = {
    "in-process": InProcessTransport,
    "in-process-json": lambda: InProcessTransport(serialize=True),
}


@pytest.fixture(params=sorted(IMPLEMENTATIONS))
def transport(request: pytest.FixtureRequest) -> Transport:
    t = IMPLEMENTATIONS[request.param]()
    t.setup()
    return t


def test_is_a_transport(transport: Transport) -> None:
    assert isinstance(transport, Transport)


def test_every_subscriber_gets_every_message_once_in_order(transport: Transport) -> None:
    got_a: list[Message] = []
    got_b: list[Message] = []
    transport.subscribe("pose", got_a.append)
    transport.subscribe("pose", got_b.append)
    for i in range(5):
        transport.publish("pose", Pose("R1", float(i), x=float(i)))
    transport.publish("status", GoalArrival("R1", 9.0, robot="R1", goal="G1"))
    assert got_a == []  # nothing inside publish
    transport.deliver()
    assert [m.time for m in got_a] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert [m.time for m in got_b] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert all(isinstance(m, Pose) for m in got_a)
    transport.deliver()
    assert len(got_a) == 5


def test_handlers_may_publish(transport: Transport) -> None:
    got: list[Message] = []

    def echo(m: Message) -> None:
        transport.publish("echo", GoalArrival("base", m.time, robot="R1", goal="G2"))

    transport.subscribe("status", echo)
    transport.subscribe("echo", got.append)
    transport.publish("status", GoalArrival("R1", 1.0, robot="R1", goal="G1"))
    transport.deliver()
    assert len(got) == 1 and isinstance(got[0], GoalArrival) and got[0].goal == "G2"


def test_after_shutdown_nothing_is_sent(transport: Transport) -> None:
    got: list[Message] = []
    transport.subscribe("pose", got.append)
    transport.publish("pose", Pose("R1", 0.0))
    transport.shutdown()
    transport.publish("pose", Pose("R1", 1.0))
    transport.deliver()
    assert got == []
