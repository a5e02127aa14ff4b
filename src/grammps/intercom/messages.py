"""Messages between robots, path planners and the mission planner: plain JSON-able dataclasses.

Every message has a ``type`` (its registry name), :meth:`Message.to_dict` gives plain JSON data
and :func:`message_from_dict` reads it back, so any transport (in-process, Zenoh) can carry it.
Topics (see :mod:`grammps.intercom.transport`):

========================  ==================================================================
``map``                   :class:`MapUpdate` and :class:`ClearFootprint` (every robot sends)
``pose``                  :class:`Pose` (every robot, every navigator cycle)
``arcs``                  :class:`ArcSet` (each robot once: the arcs it can be advised on)
``votes/<robot>``         :class:`Votes` for that robot (from the path planner guiding it)
``assign``                :class:`Assignment` (from the mission planner)
``status``                :class:`GoalArrival`, :class:`RobotStatus` (robots to the planner)
``state``                 :class:`MissionState` (the leader, after every change; processes)
``events``                :class:`NodeEvent` (every node: its part of the run log)
``report``                :class:`NodeReport` (every node, once, when it ends)
========================  ==================================================================

On any topic a body too large for one Zenoh sample travels as :class:`Part` messages, which
the Zenoh transport joins again before anything else sees them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

__all__ = [
    "ArcSet",
    "Assignment",
    "ClearFootprint",
    "GoalArrival",
    "MapUpdate",
    "Message",
    "MissionState",
    "NodeEvent",
    "NodeReport",
    "OperatorRequest",
    "Part",
    "PathCosts",
    "Pose",
    "RobotStatus",
    "Votes",
    "message_from_dict",
]

_REGISTRY: dict[str, type[Message]] = {}


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Message:
    """Base of all messages: who sent it and when (simulated seconds)."""

    sender: str
    time: float

    type_name: ClassVar[str] = "message"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _REGISTRY[cls.type_name] = cls

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data: ``{"type": ..., field: value, ...}`` (non-finite floats as null)."""
        d = {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}
        return {"type": self.type_name, **d}


def message_from_dict(data: dict[str, Any]) -> Message:
    """The message that :meth:`Message.to_dict` wrote (``ValueError`` when malformed)."""
    kind = data.get("type")
    cls = _REGISTRY.get(str(kind))
    if cls is None:
        raise ValueError(f"unknown message type {kind!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    try:
        return cls(**{k: v for k, v in data.items() if k in names})
    except TypeError as exc:
        raise ValueError(f"malformed {kind} message: {exc}") from None


@dataclass(frozen=True)
class MapUpdate(Message):
    """Perceived obstacle state of shared-map cells after resolution reduction.

    ``cells`` are ``[row, col]`` of the shared map; ``obstacle[i]`` tells whether cell ``i`` is
    now seen as an obstacle (else free). Receivers grow obstacles and derive their own cost
    change lists (:class:`grammps.intercom.mapping.SharedMap`).
    """

    type_name: ClassVar[str] = "map_update"
    cells: list[list[int]] = field(default_factory=list)
    obstacle: list[bool] = field(default_factory=list)


@dataclass(frozen=True)
class ClearFootprint(Message):
    """The sender stood here (``polygon``, world points) and is leaving: whatever was mapped
    under it was the sender itself, so receivers clear those cells."""

    type_name: ClassVar[str] = "clear_footprint"
    polygon: list[list[float]] = field(default_factory=list)


@dataclass(frozen=True)
class Pose(Message):
    """Position sharing: a robot's pose and state.

    ``moving`` is false while the robot stands still (stopped, waiting, idle, failed);
    ``length`` and ``width`` are its body, ``radius`` the circle around it.
    """

    type_name: ClassVar[str] = "pose"
    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0
    speed: float = 0.0
    moving: bool = False
    priority: int = 0
    radius: float = 0.0
    length: float = 0.0
    width: float = 0.0


@dataclass(frozen=True)
class ArcSet(Message):
    """The arcs a robot's navigator chooses among, as the path planners vote on them.

    ``arcs[a]`` is ``[heading, curvature, length]``: arc ``a`` leaves the robot's position in
    the direction ``heading`` (radians from the robot's heading), turns with ``curvature``
    (1/m, ``> 0`` towards increasing heading) and is ``length`` metres long. A car's arc
    driven backward is the arc of heading ``pi`` and the opposite curvature.
    """

    type_name: ClassVar[str] = "arc_set"
    arcs: list[list[float]] = field(default_factory=list)


@dataclass(frozen=True)
class Votes(Message):
    """A path planner's advice to one robot: one vote per arc of its :class:`ArcSet`.

    The paper's votes (:func:`grammps.paths.votes.arc_votes`): in ``[-1, 1]``, higher is
    better; ``None`` marks an arc the planner vetoes (it runs into an obstacle of the planning
    map or off it). The navigator may ignore them. ``pose`` is the robot pose ``[x, y,
    heading]`` the votes were computed from.
    """

    type_name: ClassVar[str] = "votes"
    robot: str = ""
    goal: str = ""
    pose: list[float] = field(default_factory=list)
    votes: list[float | None] = field(default_factory=list)


@dataclass(frozen=True)
class Assignment(Message):
    """The mission planner's word to one robot: its next goal (None: stand by) and the route.

    ``aside``: with no goal, a point ``[x, y]`` to move to, out of the other robots' way
    (their goals and paths); None: stand where it is.
    """

    type_name: ClassVar[str] = "assignment"
    robot: str = ""
    goal: str | None = None
    route: list[str] = field(default_factory=list)
    aside: list[float] | None = None


@dataclass(frozen=True)
class GoalArrival(Message):
    """A robot reached its assigned goal."""

    type_name: ClassVar[str] = "goal_arrival"
    robot: str = ""
    goal: str = ""


@dataclass(frozen=True)
class RobotStatus(Message):
    """A robot's health: ``state`` is ``"ok"`` or ``"failed"``."""

    type_name: ClassVar[str] = "robot_status"
    robot: str = ""
    state: str = "ok"


@dataclass(frozen=True)
class MissionState(Message):
    """The leader's replicated mission state, published after every change (topic ``state``).

    Every node keeps the latest one: the one of the highest ``(term, revision)``. ``term``
    counts leaders (each new leader takes the term after the latest it holds), ``revision`` the
    leader's changes. ``start`` is the wall-clock instant (UNIX seconds) mission time counts
    from and ``scale`` the mission seconds per wall second. ``visits`` are the completed visits
    ``[robot, goal, time]`` in the order they were credited; ``failed`` the failed robots and
    ``failed_times`` when each failed; ``lost`` those of them failed because their liveliness
    token went (they rejoin when it comes back); ``plan`` each robot's route; ``assigned`` each
    robot's current goal (None: standing by); ``holding`` the goal a robot reported standing on;
    ``acked`` every goal arrival ``[robot, goal, time]`` the mission planner has taken in (a
    robot repeats an arrival until it is here); ``leaders`` each leader ``[robot, time]`` since
    the start; ``status`` ``"starting"``, ``"running"``, ``"complete"`` or ``"incomplete"``;
    ``end_time`` when it ended (None: not yet); ``unreachable`` goals the last plan could not
    reach; ``replans`` plans made so far.

    After an amendment, ``mission`` is the amended mission's text, in force since mission time
    ``mission_since`` and from visit ``mission_from`` on (the visits before it are the record
    only); ``added_goals`` the positions of the goals amendments brought (name -> ``[x,
    y]``); ``scheduled`` how many of the scenario's scheduled amendments have been applied.
    ``remaining`` is what is left of the mission as text (what an operator edits; ``""``: not
    given) and ``cost`` the current plan's cost (None: none). These six are optional on the
    wire (left out while they hold their defaults, so that such a state is the first
    version's).
    """

    type_name: ClassVar[str] = "mission_state"
    term: int = 0
    revision: int = 0
    leader: str = ""
    start: float = 0.0
    scale: float = 1.0
    mission: str = ""
    visits: list[list[Any]] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    failed_times: list[float] = field(default_factory=list)
    lost: list[str] = field(default_factory=list)
    plan: dict[str, list[str]] = field(default_factory=dict)
    assigned: dict[str, str | None] = field(default_factory=dict)
    holding: dict[str, str] = field(default_factory=dict)
    acked: list[list[Any]] = field(default_factory=list)
    leaders: list[list[Any]] = field(default_factory=list)
    status: str = "starting"
    end_time: float | None = None
    unreachable: list[str] = field(default_factory=list)
    replans: int = 0
    mission_since: float = 0.0
    mission_from: int = 0
    added_goals: dict[str, list[float]] = field(default_factory=dict)
    scheduled: int = 0
    remaining: str = ""
    cost: float | None = None


@dataclass(frozen=True)
class PathCosts(Message):
    """The costs of the path planners a node hosts (topic ``costs``), for the leader to plan on.

    Row ``i`` is the goal ``hosted[i]``: ``robot_costs[i][j]`` is the cost from robot
    ``robots[j]``'s position to it, ``goal_costs[i][j]`` from goal ``goals[j]`` to it (0 for
    itself); ``None``: unreachable. Costs are path lengths on the sender's replica of the shared
    map. ``version`` increases with every table the sender publishes. (Lists, not maps: a
    mission may have more goals than a wire map may have entries.)
    """

    type_name: ClassVar[str] = "path_costs"
    version: int = 0
    robots: list[str] = field(default_factory=list)
    goals: list[str] = field(default_factory=list)
    hosted: list[str] = field(default_factory=list)
    robot_costs: list[list[float | None]] = field(default_factory=list)
    goal_costs: list[list[float | None]] = field(default_factory=list)

    def table(self) -> dict[str, tuple[dict[str, float | None], dict[str, float | None]]]:
        """Hosted goal -> (robot -> cost to it, goal -> cost to it)."""
        return {
            g: (dict(zip(self.robots, rc, strict=True)), dict(zip(self.goals, gc, strict=True)))
            for g, rc, gc in zip(self.hosted, self.robot_costs, self.goal_costs, strict=True)
        }


@dataclass(frozen=True)
class NodeEvent(Message):
    """An event of a node's run log (topic ``events``): ``event`` is its name, ``data`` its
    other fields (plain JSON-like data), as in ``events.jsonl``."""

    type_name: ClassVar[str] = "node_event"
    event: str = ""
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class OperatorRequest(Message):
    """An operator's request to the leader (topic ``operator``; the sender is the operator's
    name, not a robot's): ``action`` ``"amend"`` (``mission`` replaces what is left, with the
    new ``goals``, name -> ``[x, y]``) or ``"fail"`` (``robot`` is failed where it stands).
    ``request`` numbers the sender's requests: the leader's answer is an event (``amended``,
    ``amendment_refused``, ``failed_by_operator``, ``request_refused``) carrying it and the
    operator's name."""

    type_name: ClassVar[str] = "operator_request"
    request: int = 0
    action: str = "amend"
    mission: str = ""
    goals: dict[str, list[float]] = field(default_factory=dict)
    robot: str | None = None


@dataclass(frozen=True)
class Part(Message):
    """Piece ``index`` of ``count`` of a body too large for one Zenoh sample (any topic).

    A link in Zenoh's low-latency mode carries a sample only whole, in one batch (about
    48 KB); the transport cuts a larger body into parts of at most
    :attr:`~grammps.intercom.zenoh_transport.ZenohParams.part_bytes` and joins them again on
    arrival. A part's envelope (``seq``, ``run``, ``stamp``, ``time``) is the whole body's;
    ``data`` is its slice of the whole body's bytes, in order.
    """

    type_name: ClassVar[str] = "part"
    index: int = 0
    count: int = 0
    data: bytes = b""


@dataclass(frozen=True)
class NodeReport(Message):
    """What a node reports when it ends (topic ``report``): its robot's odometer, safety
    counts, final state and pose, exit status and transport statistics (plain data)."""

    type_name: ClassVar[str] = "node_report"
    robot: str = ""
    exit: int = 0
    state: str = ""
    pose: list[float] = field(default_factory=list)
    distance: float = 0.0
    collisions: int = 0
    too_close: int = 0
    min_gap: float | None = None
    stats: dict[str, Any] = field(default_factory=dict)
