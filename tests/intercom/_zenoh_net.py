"""Helpers for the Zenoh transport tests on loopback: a free port, delivering until a
condition holds, waiting for a subscription to get through, counting what arrived (every wait
bounded)."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

from grammps.intercom.messages import GoalArrival, Message
from grammps.intercom.zenoh_transport import ZenohTransport


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def pump(*ts: ZenohTransport, until: Callable[[], bool], timeout: float = 5.0) -> bool:
    """Deliver on every transport until ``until()`` holds (or ``timeout`` seconds)."""
    deadline = time.monotonic() + timeout
    while True:
        for t in ts:
            t.deliver()
        if until():
            return True
        if time.monotonic() > deadline:
            return False
        ts[0].wait(0.01)


def settle(*ts: ZenohTransport, seconds: float = 0.3) -> None:
    """Deliver for ``seconds`` (to show that nothing more comes)."""
    pump(*ts, until=lambda: False, timeout=seconds)


def received(stats: dict[str, object], topic: str) -> int:
    """Bodies received on ``topic`` in a transport's ``stats()``."""
    got = stats["received"]
    assert isinstance(got, dict)
    return int(got.get(topic, {}).get("messages", 0))


def link(
    src: ZenohTransport, dst: ZenohTransport, topic: str, probe: Message | None = None
) -> None:
    """Publish probes (sender ``R_probe``) on ``topic`` until ``dst``'s subscription is through
    (a publication made before would reach nobody)."""
    heard: list[Message] = []
    dst.subscribe(topic, heard.append)
    for i in range(300):
        m = probe or GoalArrival("R_probe", float(i), robot="R_probe", goal="probe")
        src.publish(topic, m)
        if pump(dst, src, until=lambda: bool(heard), timeout=0.02):
            settle(dst, src, seconds=0.05)  # probes still on their way
            return
    raise AssertionError(f"the subscription to {topic!r} never got through")


def publish_until_heard(
    src: ZenohTransport, dst: ZenohTransport, topic: str, got: list[Message], sender: str,
    start: int = 0,
) -> list[Message]:  # fmt: skip
    """Publish arrivals of ``sender`` (goals ``G<start>``, ...) on ``topic`` from ``src`` until
    ``dst`` has delivered something into ``got`` (5 s at most); what was published."""
    sent: list[Message] = []
    i = start
    deadline = time.monotonic() + 5
    while not got and time.monotonic() < deadline:
        m = GoalArrival(sender, float(i), robot=sender, goal=f"G{i}")
        src.publish(topic, m)
        sent.append(m)
        i += 1
        pump(dst, until=lambda: bool(got), timeout=0.05)
    return sent
