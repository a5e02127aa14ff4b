"""Helpers for the Zenoh transport tests on loopback: a free port, and delivering until a
condition holds (every wait bounded)."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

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
