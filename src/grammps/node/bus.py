"""A node's side of the Zenoh transport: one subscription per topic, checked, then fanned out.

:class:`NodeBus` sits between a :class:`~grammps.intercom.zenoh_transport.ZenohTransport` and
the parts of one node (its robot, the leader's base station, the node itself). It subscribes
to each topic once and hands a message to the parts only when it is *admissible*
(:func:`admissible`): from a robot of the mission, about that robot, naming known goals. A
valid message from an unknown sender, or one that names another robot as its own, is dropped
with one log line and counted, and changes nothing.

A part talks through a :class:`Link` (the :class:`~grammps.intercom.transport.Transport`
protocol): its subscriptions can be dropped all at once (:meth:`Link.close`, when a node stops
leading), and what it publishes can be sent under another sender name (the base station
writes ``"base"``; on the network the leader's robot name is the sender).
"""

from __future__ import annotations

import dataclasses
import logging
from collections import defaultdict
from collections.abc import Callable, Iterable

from grammps.intercom.messages import (
    Assignment,
    ClearFootprint,
    GoalArrival,
    MapUpdate,
    Message,
    MissionState,
    NodeReport,
    OperatorRequest,
    PathCosts,
    RobotStatus,
    Votes,
)
from grammps.intercom.transport import Handler
from grammps.intercom.zenoh_transport import ZenohTransport

__all__ = ["Link", "NodeBus", "admissible"]

_log = logging.getLogger(__name__)


def admissible(message: Message, robots: frozenset[str], goals: frozenset[str]) -> str | None:
    """Why ``message`` is not for this mission (None: it is).

    Every message comes from a robot of the mission; arrivals, statuses and reports are about
    their sender; goals named are goals of the mission (a mission state may name the goals its
    amendments brought, in its ``added_goals``: the bus knows them from then on); votes and
    assignments are for a robot
    of the mission; a mission state's leader is its sender.
    """
    if isinstance(message, OperatorRequest):  # from an operator: not a robot of the mission
        if message.sender in robots:
            return f"{message.sender} is a robot, not an operator"
        if message.action == "fail" and message.robot not in robots:
            return f"a request to fail an unknown robot ({message.robot!r})"
        return None
    if message.sender not in robots:
        return f"unknown sender {message.sender!r}"
    if isinstance(message, GoalArrival | RobotStatus | NodeReport) and (
        message.robot != message.sender
    ):
        return f"{message.sender} reports for {message.robot!r}"
    if isinstance(message, GoalArrival) and message.goal not in goals:
        return f"unknown goal {message.goal!r}"
    if isinstance(message, Votes) and (message.robot not in robots or message.goal not in goals):
        return f"votes for unknown robot or goal ({message.robot!r}, {message.goal!r})"
    if isinstance(message, Assignment) and (
        message.robot not in robots
        or (message.goal is not None and message.goal not in goals)
        or any(g not in goals for g in message.route)
    ):
        return f"an assignment naming an unknown robot or goal ({message.robot!r})"
    if isinstance(message, MissionState):
        names = [*message.failed, *message.lost, *message.plan, *message.assigned, *message.holding]
        names += [str(v[0]) for v in message.visits] + [str(v[0]) for v in message.acked]
        named_goals = [str(v[1]) for v in message.visits] + [str(v[1]) for v in message.acked]
        named_goals += [g for rt in message.plan.values() for g in rt]
        named_goals += [g for g in message.assigned.values() if g is not None]
        named_goals += list(message.holding.values())
        if message.leader != message.sender:
            return f"{message.sender} publishes a state led by {message.leader!r}"
        if not set(message.lost) <= set(message.failed):
            return "a mission state naming lost robots that are not failed"
        known = goals | set(message.added_goals)  # the goals its amendments brought
        if any(n not in robots for n in names) or any(g not in known for g in named_goals):
            return "a mission state naming unknown robots or goals"
    if isinstance(message, PathCosts):
        named_goals = [*message.goals, *message.hosted]
        if any(n not in robots for n in message.robots) or any(g not in goals for g in named_goals):
            return "path costs naming unknown robots or goals"
    if isinstance(message, MapUpdate | ClearFootprint):
        return None
    return None


class NodeBus:
    """One node's fan-out over a Zenoh transport.

    Parameters
    ----------
    transport
        The node's transport (set up and delivered by the node).
    robots, goals
        The mission's robot and goal names: messages from or about anything else are dropped.
    """

    def __init__(
        self, transport: ZenohTransport, robots: Iterable[str], goals: Iterable[str]
    ) -> None:
        self.transport = transport
        self.robots = frozenset(robots)
        self.goals = frozenset(goals)
        self._handlers: dict[str, list[tuple[int, Handler]]] = defaultdict(list)
        self._next_owner = 0
        self.refused: dict[str, int] = defaultdict(int)

    def owner(self) -> int:
        """A new owner id for :meth:`subscribe` (one per link)."""
        self._next_owner += 1
        return self._next_owner

    def subscribe(self, topic: str, handler: Handler, owner: int = 0) -> None:
        """Call ``handler`` with every admissible message on ``topic``."""
        first = topic not in self._handlers
        self._handlers[topic].append((owner, handler))
        if first:

            def fan_out(m: Message) -> None:
                self._dispatch(topic, m)

            self.transport.subscribe(topic, fan_out)

    def drop(self, owner: int) -> None:
        """Forget every subscription of ``owner``."""
        for topic, hs in self._handlers.items():
            self._handlers[topic] = [(o, h) for o, h in hs if o != owner]

    def _dispatch(self, topic: str, message: Message) -> None:
        why = admissible(message, self.robots, self.goals)
        if why is not None:
            self.refused[why.split(" ")[0]] += 1
            _log.warning("ignored a %s on %s: %s", message.type_name, topic, why)
            return
        if isinstance(message, MissionState) and not set(message.added_goals) <= self.goals:
            self.goals = self.goals | set(message.added_goals)  # amendments brought them
        for _, h in list(self._handlers.get(topic, ())):
            h(message)

    def publish(self, topic: str, message: Message) -> None:
        """Send on the transport."""
        self.transport.publish(topic, message)


class Link:
    """A part's :class:`~grammps.intercom.transport.Transport` on a :class:`NodeBus`.

    Parameters
    ----------
    bus
        The node's bus.
    sender
        When given, what the part publishes is sent with this sender name.
    accept
        When given, a message reaches the part only when ``accept(topic, message)``.
    on_publish
        Called with ``(topic, message)`` for each message the part publishes (as sent).
    hold
        Topics whose publications wait for :meth:`flush` (the leader's assignments wait for
        the mission state that explains them).
    """

    def __init__(
        self,
        bus: NodeBus,
        *,
        sender: str | None = None,
        accept: Callable[[str, Message], bool] | None = None,
        on_publish: Callable[[str, Message], None] | None = None,
        hold: Iterable[str] = (),
    ) -> None:
        self.bus = bus
        self.sender = sender
        self.accept = accept
        self.on_publish = on_publish
        self.hold = frozenset(hold)
        self._owner = bus.owner()
        self._held: list[tuple[str, Message]] = []
        self._open = True

    def setup(self) -> None:
        """Nothing: the node opens the transport."""

    def publish(self, topic: str, message: Message) -> None:
        """Send ``message`` (as :attr:`sender`, when set)."""
        if not self._open:
            return
        if self.sender is not None and message.sender != self.sender:
            message = dataclasses.replace(message, sender=self.sender)
        if topic.partition("/")[0] in self.hold:
            self._held.append((topic, message))
            return
        self._send(topic, message)

    def _send(self, topic: str, message: Message) -> None:
        self.bus.publish(topic, message)
        if self.on_publish is not None:
            self.on_publish(topic, message)

    def flush(self) -> None:
        """Send the held publications."""
        held, self._held = self._held, []
        for topic, message in held:
            self._send(topic, message)

    def subscribe(self, topic: str, handler: Handler) -> None:
        """Call ``handler`` with the admissible messages on ``topic`` it accepts."""
        accept = self.accept

        def call(m: Message) -> None:
            if self._open and (accept is None or accept(topic, m)):
                handler(m)

        self.bus.subscribe(topic, call, self._owner)

    def deliver(self) -> int:
        """Nothing: the node delivers the transport."""
        return 0

    def shutdown(self) -> None:
        """Drop this part's subscriptions and held messages; later publications are dropped."""
        self._open = False
        self._held.clear()
        self.bus.drop(self._owner)
