"""The transport: how messages get from one part of the system to the others.

:class:`Transport` is the protocol; :class:`InProcessTransport` carries messages between parts
in one process (the simulation). A network transport (Zenoh) can replace it without touching the
rest, as long as it keeps the semantics documented on the protocol.
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Callable
from typing import Protocol, runtime_checkable

from grammps.intercom.messages import Message, message_from_dict

__all__ = ["Handler", "InProcessTransport", "Transport"]

#: a subscriber's callback
Handler = Callable[[Message], None]


@runtime_checkable
class Transport(Protocol):
    """Publish/subscribe over named topics.

    Semantics every implementation keeps: a message published on a topic reaches every handler
    subscribed to that topic, each exactly once, in publication order per publisher; delivery
    happens in :meth:`deliver` (never inside :meth:`publish`), so a handler may publish.
    """

    def setup(self) -> None:
        """Connect (may do I/O)."""
        ...

    def publish(self, topic: str, message: Message) -> None:
        """Send ``message`` on ``topic``."""
        ...

    def subscribe(self, topic: str, handler: Handler) -> None:
        """Call ``handler`` with every message later published on ``topic``."""
        ...

    def deliver(self) -> int:
        """Hand every message sent so far to its subscribers; returns how many deliveries."""
        ...

    def shutdown(self) -> None:
        """Disconnect; later publications are dropped."""
        ...


class InProcessTransport:
    """A transport within one process: a queue drained by :meth:`deliver`.

    Parameters
    ----------
    serialize
        Round-trip every message through JSON text, as a network would (slower; tests use it to
        prove the messages are plain data).

    Examples
    --------
    >>> from grammps.intercom.messages import GoalArrival
    >>> t = InProcessTransport()
    >>> got = []
    >>> t.subscribe("status", got.append)
    >>> t.publish("status", GoalArrival("R1", 3.0, robot="R1", goal="G1"))
    >>> t.deliver(), got[0].goal
    (1, 'G1')
    """

    def __init__(self, *, serialize: bool = False) -> None:
        self.serialize = serialize
        self._subs: dict[str, list[Handler]] = {}
        self._queue: deque[tuple[str, Message]] = deque()
        self._open = True
        self.sent = 0
        self.delivered = 0

    def setup(self) -> None:
        """Nothing to connect in one process."""
        self._open = True

    def publish(self, topic: str, message: Message) -> None:
        """Queue ``message`` for the subscribers of ``topic``."""
        if not self._open:
            return
        if self.serialize:
            message = message_from_dict(json.loads(json.dumps(message.to_dict())))
        self._queue.append((topic, message))
        self.sent += 1

    def subscribe(self, topic: str, handler: Handler) -> None:
        """Add a subscriber."""
        self._subs.setdefault(topic, []).append(handler)

    def deliver(self) -> int:
        """Deliver the queue, including what handlers publish meanwhile."""
        n = 0
        while self._queue:
            topic, msg = self._queue.popleft()
            for h in self._subs.get(topic, ()):
                h(msg)
                n += 1
        self.delivered += n
        return n

    def shutdown(self) -> None:
        """Drop pending messages and refuse new ones."""
        self._queue.clear()
        self._open = False
