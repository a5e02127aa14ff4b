"""One robot's process: its vehicle, navigator and Intercom over Zenoh, and the leader's planners
while it leads.

:class:`Node` (a Behaviour: ``setup``, ``tick``, ``shutdown``; :meth:`Node.run` loops) holds

* its **robot** (:class:`~grammps.sim.robot.Robot`): a vehicle simulated against the
  scenario's true world (obstacle events included), its sensor and own navigator, stepping by
  the scenario's ``dt`` on mission time;
* its **replica of the shared map** (:class:`~grammps.intercom.mapping.SharedMap`), the
  others' poses and arc sets, and the **latest mission state** (the highest ``(term,
  revision)``, :func:`~grammps.node.mission.newer`);
* the **leader** (:class:`~grammps.node.mission.Leader`) while it is the first robot, in the
  scenario's order, whose liveliness token is alive and that the mission state does not name
  failed.

Mission time is wall-clock time since the start instant of the mission state, times its
scale. Before the start, nobody leads until every robot's token is alive (or
:attr:`NodeParams.startup_timeout` has passed): then the first of them publishes the start.

A robot repeats each goal arrival every :attr:`NodeParams.repeat_period` seconds until the
mission state acknowledges it. A robot the mission state names failed (it hung past the lease,
or its link was lost, and came back) stops where it is until the leader takes it back in (its
token seen again). A node that sees no quorum (:func:`~grammps.node.mission.quorum`) is cut
off: it does not lead, finishes its current visit and then stops and waits; it follows the
leader again when the quorum comes back.
"""

from __future__ import annotations

import json
import logging
import math
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grammps.intercom.mapping import SharedMap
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
    PathCosts,
    Pose,
    RobotStatus,
    Votes,
)
from grammps.intercom.transport import InProcessTransport, Transport
from grammps.intercom.wire import MAX_STR
from grammps.intercom.zenoh_transport import ZenohParams, ZenohTransport
from grammps.node.bus import Link, NodeBus
from grammps.node.hosting import PlannerHost
from grammps.node.mission import (
    Leader,
    LeaderWitness,
    MissionContext,
    leader_of,
    newer,
    quorum,
    state_publishers,
)
from grammps.sim.loop import StartMap, body_in_obstacle, goal_positions, rects_gap, start_map
from grammps.sim.parts import default_vehicle, navigator_factory
from grammps.sim.robot import Robot, RobotState, Sensor
from grammps.sim.scenario import FailEvent, ObstacleEvent, SimScenario

__all__ = ["EXIT_COMPLETE", "EXIT_INCOMPLETE", "Node", "NodeParams", "make_robot", "warm_kernels"]

_log = logging.getLogger(__name__)

#: exit status of a node whose mission was completed
EXIT_COMPLETE = 0
#: exit status of a node whose mission ended incomplete (or that never started)
EXIT_INCOMPLETE = 1


@dataclass(frozen=True)
class NodeParams:
    """How a node runs.

    Parameters
    ----------
    robot
        The robot this node is.
    transport
        Mission id, endpoints, mode and lease of its Zenoh session.
    time_scale
        Mission seconds per wall second, when this node publishes the start.
    startup_timeout
        Wall seconds to wait for every robot's token before the first leader starts anyway
        (the missing robots are failed).
    repeat_period
        Wall seconds between repeats of an unacknowledged goal arrival.
    state_period
        Wall seconds between the leader's repeats of the current mission state.
    linger
        Wall seconds a node stays on the network after the mission ended (so that its last
        messages and report get out).
    max_lag
        Mission seconds the robot may fall behind mission time before it skips ahead.
    heartbeat
        Wall seconds after which a node that sent nothing sends its robot's pose.
    """

    robot: str
    transport: ZenohParams
    time_scale: float = 1.0
    startup_timeout: float = 60.0
    repeat_period: float = 0.3
    state_period: float = 1.0
    linger: float = 1.0
    max_lag: float = 2.0
    heartbeat: float = 1.0

    def __post_init__(self) -> None:
        if not (isinstance(self.time_scale, int | float) and 1e-3 <= self.time_scale <= 1e3):
            raise ValueError(f"time scale must be in [0.001, 1000], got {self.time_scale!r}")
        for name in (
            "startup_timeout",
            "repeat_period",
            "state_period",
            "linger",
            "max_lag",
            "heartbeat",
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0 <= v <= 3600):
                raise ValueError(f"{name} must be seconds in [0, 3600], got {v!r}")


@dataclass
class _Safety:
    collisions: int = 0
    too_close: int = 0
    min_gap: float = math.inf
    logged: int = 0
    pairs: set[str] = field(default_factory=set)


class Node:
    """One robot's process on the network.

    Parameters
    ----------
    scenario
        The scenario (seed and step options applied), the same on every node.
    params
        This node's parameters.
    clock
        Wall clock (UNIX seconds; tests may pass their own).
    """

    def __init__(
        self,
        scenario: SimScenario,
        params: NodeParams,
        *,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.ctx = MissionContext.of(scenario)
        if params.robot not in self.ctx.order:
            from grammps.errors import InputError

            raise InputError(
                f"--robot {params.robot!r}: {scenario.name} has no such robot (its robots: "
                f"{', '.join(self.ctx.order)})"
            )
        self.params = params
        self.name = params.robot
        self.clock = clock
        self.transport = ZenohTransport(params.transport)
        self.bus = NodeBus(self.transport, self.ctx.order, self.ctx.goals)
        self.state: MissionState | None = None
        #: the members' claims to lead: whom a node that holds no state yet believes
        self.witness = LeaderWitness(self.ctx.order)
        self._claims = 0
        self.leader: Leader | None = None
        self._leader_link: Link | None = None
        self.others: dict[str, Pose] = {}
        self.arcs: dict[str, ArcSet] = {}
        self.lost: set[str] = set()
        self.pending_arrivals: list[GoalArrival] = []
        #: this node's share of a step, ``index / n`` in the scenario's robot order: its robot
        #: steps at mission times ``(k + phase) * dt`` and its hosted path planners run at
        #: ``(k + phase)`` of their period; nodes on one clock grid would all perceive, plan and
        #: publish at the same instant, and their messages would queue behind each other's work
        self.phase = self.ctx.order.index(self.name) / len(self.ctx.order)
        self.sim_time = self.phase * self.ctx.params.dt
        self.exit_status: int | None = None
        self.safety = _Safety()
        self._started_robot = False
        self._stopping = False
        self._t_wall0 = 0.0
        self._next_repeat = 0.0
        self._next_state = 0.0
        self._next_arcs = 0.0
        self._next_path = 0.0
        self._next_mission = 0.0
        self._next_host = self.phase * self._host_period()
        self.host: PlannerHost | None = None
        self._ended_at: float | None = None
        self._event_seq = 0
        self._failed_self = False
        self._lag_logged = False
        self._lost_at: dict[str, float] = {}
        self._rejoining: set[str] = set()
        #: whether this node sees no quorum (:func:`~grammps.node.mission.quorum`)
        self.cut_off = False
        #: wall clock of the previous cycle, and until when a node back from a stall (its
        #: process stopped, its host hung) claims no leadership: what it saw before the stall
        #: is stale, the others' tokens may not have reached it again yet
        self._last_cycle: float | None = None
        self._hold_until = 0.0
        #: the transport's sent count when it last changed, and when (wall): a node that sent
        #: nothing for a second sends its pose (it is there; a secure ring's presence)
        self._sent_mark = -1
        self._sent_at = 0.0

    # -- life cycle ------------------------------------------------------------------------

    def setup(self) -> None:
        """Build the world and the robot, open the session, hold the token.

        Raises
        ------
        grammps.intercom.zenoh_transport.TransportError
            The session cannot be opened (an endpoint in use).
        """
        self._t_wall0 = self.clock()
        sc = self.ctx.scenario
        known = start_map(sc)
        self.world = known.world
        self.truth = self.world.occupancy.astype(np.uint8)
        self.shared: SharedMap = known.shared
        self.robot_link = Link(self.bus, accept=self._robot_accepts, on_publish=self._published)
        self.robot = make_robot(
            sc, self.name, self.ctx.order.index(self.name), self.robot_link, known
        )
        self._obstacle_events: list[ObstacleEvent] = sorted(
            (e for e in sc.events if isinstance(e, ObstacleEvent)), key=lambda e: e.at
        )
        for ev in sc.events:
            if isinstance(ev, FailEvent) and ev.robot == self.name:
                if ev.at is not None:
                    self.robot.fail_at = ev.at
                elif ev.on_goal is not None:
                    self.robot.fail_on_goal.add(ev.on_goal)
        self.bus.subscribe("pose", self._on_pose)
        self.bus.subscribe("arcs", self._on_arcs)
        self.bus.subscribe("map", self._on_map)
        self.bus.subscribe("status", self._on_status)
        self.bus.subscribe("state", self._on_state)
        self.bus.subscribe("costs", self._on_costs)
        self.bus.subscribe("operator", self._on_operator)
        self.host = PlannerHost(self.ctx, self.name, self.shared)
        # load (or compile) the planners' kernels before joining: any node may come to lead,
        # and a node busy loading would hold messages back
        warm_kernels(sc, self.name)
        self.transport.watch_alive(self._on_appear, self._on_disappear)
        self.transport.declare_alive(self.name)
        self.transport.setup()
        # the robot listens from the moment the node joins: the first assignment goes out with
        # the first mission state, and a robot set up only after that state would miss it
        self._start_robot()

    def shutdown(self) -> None:
        """Leave the network (the token goes with the session)."""
        if self._leader_link is not None:
            self._leader_link.shutdown()
        if self._started_robot:
            self.robot.shutdown()
        self.transport.shutdown()

    def stop(self) -> None:
        """Ask :meth:`run` to end at the next cycle (SIGTERM, SIGINT)."""
        self._stopping = True

    # -- mission time ------------------------------------------------------------------------

    def mission_time(self) -> float | None:
        """Mission seconds now (None: not started)."""
        s = self.state
        if s is None or s.status == "starting":
            return None
        return max(0.0, (self.clock() - s.start) * s.scale)

    # -- messages -----------------------------------------------------------------------------

    def _robot_accepts(self, topic: str, m: Message) -> bool:
        """Assignments and votes only from whom the mission state names as their source (the
        leader computes both): a member that does not lead steers no robot."""
        if isinstance(m, Assignment | Votes) and m.sender not in self._leaders():
            self.bus.refused[f"not-leader:{m.type_name}"] += 1
            return False
        return True

    def _leaders(self) -> set[str]:
        """Whom assignments and mission states are taken from: the mission state's leader and
        the one this node would elect (:func:`~grammps.node.mission.state_publishers`)."""
        alive = self.transport.alive() | {self.name}
        return state_publishers(self.ctx.order, alive, self.state, self.lost)

    def _published(self, topic: str, m: Message) -> None:
        if isinstance(m, GoalArrival):
            self.pending_arrivals.append(m)

    def _on_pose(self, m: Message) -> None:
        assert isinstance(m, Pose)
        if m.sender != self.name:
            self.others[m.sender] = m

    def _on_arcs(self, m: Message) -> None:
        assert isinstance(m, ArcSet)
        self.arcs[m.sender] = m

    def _on_map(self, m: Message) -> None:
        if self.leader is not None:
            return  # the base station applies it to the same shared map
        if isinstance(m, MapUpdate):
            self.shared.apply(m)
        elif isinstance(m, ClearFootprint):
            self.shared.clear(m)

    def _on_status(self, m: Message) -> None:
        if self.leader is None:
            return
        if isinstance(m, GoalArrival):
            self.leader.arrival(m.robot, m.goal, m.time)
        elif isinstance(m, RobotStatus) and m.state == "failed":
            self.leader.failed_status(m.robot, m.time)

    def _on_costs(self, m: Message) -> None:
        assert isinstance(m, PathCosts)
        if self.leader is not None:
            self.leader.take_costs(m)

    def _on_operator(self, m: Message) -> None:
        """An operator's request (the leader alone acts on it): its answer is an event naming
        the request and the operator."""
        assert isinstance(m, OperatorRequest)
        leader, t = self.leader, self.mission_time()
        if leader is None or t is None:
            return
        tag = {"request": m.request, "operator": m.sender}
        if m.action == "amend":
            n = len(leader.base.events)
            goals = {g: (float(xy[0]), float(xy[1])) for g, xy in m.goals.items()}
            leader.amend(m.mission, goals, t)
            answered = False
            for e in leader.base.events[n:]:
                if e.get("event") in ("amended", "amendment_refused"):
                    e.update(tag)
                    answered = True
            if not answered:  # the mission is over
                leader.events.append(
                    {"event": "request_refused", "time": round(t, 3), **tag,
                     "error": f"the mission is {leader.status}"}
                )  # fmt: skip
        elif m.robot is not None and leader.fail(m.robot, t):
            leader.events.append(
                {"event": "failed_by_operator", "time": round(t, 3), "robot": m.robot, **tag}
            )
        else:
            leader.events.append(
                {"event": "request_refused", "time": round(t, 3), **tag,
                 "error": f"{m.robot} cannot be failed (failed already, or the mission is over)"}
            )  # fmt: skip

    def _on_state(self, m: Message) -> None:
        assert isinstance(m, MissionState)
        own = m.sender == self.name
        if not own:
            self.witness.heard(m, self.clock())
        if m.status == "starting":
            return  # a robot about to lead says so while it waits for the others
        if self.state is None and not own:
            # the first state: from the one the members' own claims and their tokens say
            # leads (LeaderWitness), whatever term another member claims
            self._adopt_witnessed()
            return
        held = self.state
        if held is not None and not newer(m, held) and not self._elected_over(m, held):
            return
        stranger = m.sender not in self._leaders()
        if (own and self.leader is None) or (not own and stranger):
            # a member that is not the leader (a stolen robot's certificate may claim any
            # term), or this node's own name while it does not lead: the state's leader or
            # the one this node elects publish states, nobody else. A new leader's first
            # state waits here until its predecessor's token has gone for this node too (its
            # states repeat every state_period).
            self.bus.refused["not-leader"] += 1
            _log.warning("ignored a mission state from %s: not the leader", m.sender)
            return
        self._take_state(m)

    def _elected_over(self, m: MissionState, held: MissionState) -> bool:
        """Whether ``m`` comes from the robot this node elects (alive, not failed in the state
        held) while the state held is another's: the elected robot's word is taken whatever
        term the held state claims (a first state taken in the moment before the leader's
        token was seen cannot hold this node to a stolen certificate's term)."""
        alive = self.transport.alive() | {self.name}
        elected = leader_of(self.ctx.order, alive, set(held.failed) | self.lost)
        return m.sender == elected and m.sender != held.leader

    def _adopt_witnessed(self) -> None:
        """Take the first mission state from the robot the witness believes, if it has one."""
        alive = self.transport.alive()
        st = self.witness.state(alive, self.transport.changed_at, self.clock())
        if st is not None and st.sender != self.name:
            self._take_state(st)

    def _take_state(self, m: MissionState) -> None:
        """Follow mission state ``m`` (admitted: from the leader)."""
        if self.leader is not None and m.sender != self.name and m.term >= self.leader.term:
            self._resign(f"{m.sender} leads term {m.term}")
        self.state = m
        self._learn_goals(m)
        acked = {(str(a[0]), str(a[1]), round(float(a[2]), 6)) for a in m.acked}
        self.pending_arrivals = [
            a for a in self.pending_arrivals if (a.robot, a.goal, round(a.time, 6)) not in acked
        ]
        if self.name in m.failed and not self._failed_self:
            self._failed_self = True
            if self.robot.state is not RobotState.FAILED:
                self._stand_by()  # out of the plan until the leader takes it back
            self._note({"event": "failed_by_leader", "robot": self.name, "leader": m.sender})
        elif self.name not in m.failed and self._failed_self:
            self._failed_self = False
            self._note({"event": "rejoined", "robot": self.name, "leader": m.sender})

    def _learn_goals(self, m: MissionState) -> None:
        """The robot learns where the goals amendments brought are (it may be sent there)."""
        r = self.robot
        for g, xy in m.added_goals.items():
            if g not in r.goal_positions:
                r.goal_positions[g] = (float(xy[0]), float(xy[1]))
                r.goal_tolerance.setdefault(g, self.ctx.params.goal_tolerance)

    def _stand_by(self) -> None:
        """Stop where the robot is (no goal, no point aside) and wait for an assignment."""
        r = self.robot
        r.goal, r.aside, r.route, r.votes = None, None, [], None
        if r.state is not RobotState.FAILED:
            r.state = RobotState.IDLE

    def _on_appear(self, robot: str) -> None:
        if robot in self.lost:
            self.lost.discard(robot)
            self._note({"event": "robot_back", "robot": robot})
        leader = self.leader
        if leader is not None and robot in leader.lost_robots and robot in leader.base.failed:
            self._rejoining.add(robot)  # taken back by the next cycle (not inside deliver)

    def _on_disappear(self, robot: str) -> None:
        if robot == self.name or robot not in self.ctx.order:
            return
        self.witness.forget(robot)
        self.lost.add(robot)
        # when the token's drop reached this process (Zenoh's thread), not when the loop got
        # round to it
        seen = self.transport.changed_at(robot) or self.clock()
        self._lost_at[robot] = seen
        if self.leader is not None:
            t = self.mission_time()
            if t is not None:
                self.leader.lost(robot, t, detected=seen)

    # -- leading ------------------------------------------------------------------------------

    def _resign(self, why: str) -> None:
        if self.leader is None:
            return
        self._note({"event": "resign", "robot": self.name, "why": why})
        assert self._leader_link is not None
        self._leader_link.shutdown()
        self.leader = None
        self._leader_link = None

    def _lead(
        self, t: float, start: float, scale: float, prior: MissionState | None = None
    ) -> None:
        """Become the leader at mission time ``t`` (from ``prior``, default: the latest state
        held), in the next term."""
        prior = prior if prior is not None else self.state
        term = (prior.term if prior is not None else 0) + 1
        # arrivals reach the base station through Leader.arrival (which drops repeats)
        link = Link(
            self.bus,
            sender=self.name,
            hold=("assign",),
            accept=lambda topic, m: (
                not isinstance(m, GoalArrival)
                and (self.leader is None or self.leader.status == "running")
            ),
        )
        leader = Leader(self.ctx, self.name, link, self.shared, term=term, start=start, scale=scale)
        self._leader_link, self.leader = link, leader
        lost = [r for r in self.ctx.order if r not in self.transport.alive() and r != self.name]
        resumed = prior if prior is not None and prior.status != "starting" else None
        leader.setup(t, arcs=self.arcs, poses=self._poses(), state=resumed, lost=lost)
        if resumed is None:
            leader.start = self.clock()  # mission time starts once the first plan is out
        self._next_path = t + self.ctx.params.path_period
        self._next_mission = t + self.ctx.params.mission_period
        self._publish_state(t, force=True)

    def _poses(self) -> dict[str, Pose]:
        out = dict(self.others)
        if self._started_robot:
            out[self.name] = self.robot.pose_message(self.sim_time)
        return out

    def _publish_state(self, t: float, *, force: bool = False) -> None:
        leader = self.leader
        if leader is None:
            return
        st = leader.state(t)
        if st is None and force:
            st = leader.current(t)
        if st is not None:
            self.bus.publish("state", st)
            self._next_state = self.clock() + self.params.state_period
        assert self._leader_link is not None
        self._leader_link.flush()
        for e in leader.drain_events():
            self._publish_event(e)

    # -- events -------------------------------------------------------------------------------

    def _note(self, e: dict[str, Any]) -> None:
        e.setdefault("time", round(self.mission_time() or 0.0, 3))
        self._publish_event(e)

    def _publish_event(self, e: dict[str, Any]) -> None:
        data = _fit(json.loads(json.dumps(e, default=str)))
        name = str(data.pop("event", "event"))
        t = float(data.get("time", self.mission_time() or 0.0) or 0.0)
        data["wall"] = round(self.clock(), 6)
        self.bus.publish("events", NodeEvent(self.name, max(0.0, t), event=name, data=data))

    # -- the loop -------------------------------------------------------------------------------

    def run(self) -> int:
        """Set up, run until the mission ends (or :meth:`stop`), leave; the exit status."""
        self.setup()
        try:
            while self.exit_status is None:
                self.tick()
            return self.exit_status
        finally:
            self.shutdown()

    def tick(self) -> None:
        """One cycle: deliver, start or step the robot, lead, repeat, wait."""
        self.transport.deliver()
        now = self.clock()
        self._heartbeat(now)
        self._note_stall(now)
        if self._stopping:
            self._finish(EXIT_INCOMPLETE, now, linger=False)
            return
        t = self.mission_time()
        if t is None:
            self._startup(now)
            self.transport.wait(0.05)
            return
        self._elect(t)
        self._step(t)
        self.transport.deliver()
        self._host_cycle(self.mission_time() or t)
        self._lead_cycles(self.mission_time() or t)
        self._repeat(now)
        st = self.state
        if st is not None and st.status in ("complete", "incomplete"):
            self._finish(EXIT_COMPLETE if st.status == "complete" else EXIT_INCOMPLETE, now)
            return
        if t > self.ctx.params.max_time + 30.0 * max(1.0, st.scale if st else 1.0):
            self._finish(EXIT_INCOMPLETE, now)  # no leader ever ended it
            return
        scale = st.scale if st is not None else 1.0
        wait = max(0.0, (self.sim_time + self.ctx.params.dt - (self.mission_time() or t)) / scale)
        if wait > 0:
            time.sleep(min(wait, 0.05))  # messages queue meanwhile; handled next cycle

    def _startup(self, now: float) -> None:
        alive = self.transport.alive()
        if self.state is None:
            self._adopt_witnessed()
        everyone = all(r in alive for r in self.ctx.order)
        waited = now - self._t_wall0 >= self.params.startup_timeout
        first = leader_of(self.ctx.order, alive | {self.name}, ()) == self.name
        if first and not (everyone or waited) and now >= self._next_state:
            self._claim_start(now)
        if not (everyone or waited):
            return
        if leader_of(self.ctx.order, alive, ()) != self.name:
            if now - self._t_wall0 >= 2 * self.params.startup_timeout + 5:
                self._finish(EXIT_INCOMPLETE, now, linger=False)
            return
        self._lead(0.0, now, self.params.time_scale)

    def _heartbeat(self, now: float) -> None:
        """Send the robot's pose when this node sent nothing for ``heartbeat`` seconds (before
        the start, or with its robot failed): its signed word that it is there."""
        if self.transport.sent != self._sent_mark:
            self._sent_mark, self._sent_at = self.transport.sent, now
        elif now - self._sent_at >= self.params.heartbeat and self._started_robot:
            self.robot_link.publish("pose", self.robot.pose_message(self.sim_time))

    def _claim_start(self, now: float) -> None:
        """The robot that will lead says so while it waits for the others' tokens (a
        ``starting`` state, every state period): an observer then never takes another
        member's claim to lead for its silence."""
        self._claims += 1
        sc = self.ctx.scenario
        self.bus.publish(
            "state",
            MissionState(
                self.name, 0.0, term=0, revision=self._claims, leader=self.name,
                scale=self.params.time_scale, mission=sc.mission or "", status="starting",
            ),
        )  # fmt: skip
        self._next_state = now + self.params.state_period

    def _start_robot(self) -> None:
        self._started_robot = True
        self.robot.setup()
        self._next_arcs = self.clock() + 2.0

    def _note_stall(self, now: float) -> None:
        """After a cycle gap longer than the lease (this process was stopped or starved), hold
        off leadership for one lease: the tokens it sees are refreshed by then, so a node back
        from a hang does not briefly take the lead from a leader that never went away."""
        lease = self.params.transport.lease_ms / 1000.0
        if self._last_cycle is not None and now - self._last_cycle > lease:
            self._hold_until = now + lease
            self._note({"event": "stalled", "robot": self.name,
                        "seconds": round(now - self._last_cycle, 3)})  # fmt: skip
        self._last_cycle = now

    def _elect(self, t: float) -> None:
        st = self.state
        if st is None or st.status != "running":
            return
        failed = set(st.failed) | self.lost
        alive = self.transport.alive() | {self.name}
        cut_off = not quorum(self.ctx.order, alive, st.failed)
        if cut_off != self.cut_off:
            self.cut_off = cut_off
            seen = sorted(alive - set(st.failed))
            self._note({"event": "cut_off" if cut_off else "link_back", "sees": seen})
            if cut_off and self.robot.goal is None:
                self._stand_by()  # no visit under way: stop now
        elected = None if cut_off else leader_of(self.ctx.order, alive, failed)
        if self.clock() < self._hold_until and elected == self.name and self.leader is None:
            return  # back from a stall: look again once the tokens are fresh
        if elected == self.name and self.leader is None and self.name not in st.failed:
            self._lead(t, st.start, st.scale)
        elif elected != self.name and self.leader is not None:
            self._resign("no quorum" if cut_off else f"{elected} comes first")
        leader = self.leader
        if leader is not None and self._rejoining:
            back = sorted(r for r in self._rejoining if r in self.transport.alive())
            self._rejoining.clear()
            if back:
                state = leader.current(t)
                for r in back:
                    state = leader.rejoined(state, r)
                for e in leader.drain_events():
                    self._publish_event(e)
                self._resign(f"rebuilt to take back {', '.join(back)}")
                self._lead(t, st.start, st.scale, prior=state)

    def _step(self, t: float) -> None:
        """Advance the robot by ``dt`` steps up to mission time ``t``."""
        p = self.ctx.params
        dt = p.dt
        if t - self.sim_time > self.params.max_lag:
            if not self._lag_logged:
                self._lag_logged = True
                self._note(
                    {"event": "lag", "robot": self.name, "behind": round(t - self.sim_time, 3)}
                )
            # on this node's grid: the last step at or before t - dt
            self.sim_time = round(t - dt - (t - dt - self.phase * dt) % dt, 9)
        steps = 0
        while self.sim_time + dt <= t + 1e-9 and steps < 8:
            steps += 1
            self.sim_time = ts = round(self.sim_time + dt, 9)
            self._world_events(ts)
            bodies = np.array(
                [(o.x, o.y, o.heading, o.length / 2, o.width / 2) for o in self.others.values()],
                dtype=np.float64,
            ).reshape(-1, 5)
            self.robot.perceive(self.truth, ts, bodies)
            self.transport.deliver()
            self.robot.tick(ts, dt)
            self._check_safety(ts)
        for e in self.robot.notes:
            self._publish_event(e)
        self.robot.notes.clear()
        if self.clock() >= self._next_arcs and self.name in self.arcs:
            self._next_arcs = self.clock() + 2.0
            self.robot_link.publish("arcs", self.arcs[self.name])

    def _world_events(self, t: float) -> None:
        while self._obstacle_events and self._obstacle_events[0].at <= t:
            ev = self._obstacle_events.pop(0)
            added = self.world.add(ev.shape)
            self.truth[added] = 1
            if self.name == self.ctx.order[0]:
                self._note({"event": "obstacle_appeared", "time": t, "cells": int(added.sum())})
            if self.robot.state is not RobotState.FAILED and self._in_obstacle():
                self.robot.fail(t)
                self._note({"event": "robot_trapped", "time": t, "robot": self.name})

    def _in_obstacle(self) -> bool:
        return body_in_obstacle(self.world, self.truth, self.robot.vehicle)

    def _check_safety(self, t: float) -> None:
        s, v = self.safety, self.robot.vehicle
        if self.robot.state is not RobotState.FAILED and self._in_obstacle():
            s.collisions += 1
            if s.collisions <= 20:
                self._note(
                    {"event": "collision", "time": t, "robot": self.name, "x": v.x, "y": v.y}
                )
        for o, b in self.others.items():
            if o < self.name:  # each pair is counted by one of its two nodes
                continue
            if math.hypot(v.x - b.x, v.y - b.y) > v.params.radius + b.radius + 5:
                continue
            gap = rects_gap(
                (v.x, v.y, v.heading, v.params.half_length, v.params.half_width),
                (b.x, b.y, b.heading, b.length / 2, b.width / 2),
            )
            s.min_gap = min(s.min_gap, gap)
            if gap < self.ctx.params.safety_gap:
                s.too_close += 1
                if s.too_close <= 20:
                    self._note(
                        {"event": "too_close", "time": t, "robots": [self.name, o], "gap": gap}
                    )

    def _lead_cycles(self, t: float) -> None:
        leader = self.leader
        if leader is None:
            return
        p = self.ctx.params
        leader.amend_tick(t)
        if t + 1e-9 >= self._next_path:
            self._next_path = max(self._next_path + p.path_period, t)
            leader.path_tick(t)
        if t + 1e-9 >= self._next_mission:
            self._next_mission = max(self._next_mission + p.mission_period, t)
            leader.mission_tick(t)
        leader.check_end(t)
        force = self.clock() >= self._next_state
        self._publish_state(t, force=force)

    def _host_period(self) -> float:
        p = self.ctx.params
        return max(p.path_period, p.mission_period / 2)

    def _host_cycle(self, t: float) -> None:
        """The hosted path planners' cycle (every half mission period, the mission planner's
        pace; at once when the placement gives this node other goals): their tables go out on
        ``costs`` (and to this node's own leader)."""
        host, st = self.host, self.state
        if host is None or st is None or st.status != "running":
            return
        if t + 1e-9 < self._next_host and not host.moved(st):
            return
        self._next_host = max(self._next_host + self._host_period(), t)
        if self._failed_self or self.cut_off or self.robot.state is RobotState.FAILED:
            return  # the placement gives its goals to the others
        positions = {r: (p.x, p.y) for r, p in self._poses().items()}
        for m in host.tick(t, st, positions):
            self.bus.publish("costs", m)
            if self.leader is not None:
                self.leader.take_costs(m)

    def _repeat(self, now: float) -> None:
        if now < self._next_repeat or not self.pending_arrivals:
            return
        self._next_repeat = now + self.params.repeat_period
        for a in list(self.pending_arrivals):
            self.bus.publish("status", a)

    # -- the end --------------------------------------------------------------------------------

    def _finish(self, status: int, now: float, *, linger: bool = True) -> None:
        if self._ended_at is None:
            self._ended_at = now
            self._publish_report(status)
        if linger and now - self._ended_at < self.params.linger:
            self.transport.wait(0.05)
            return
        self.exit_status = status

    def report(self, status: int) -> NodeReport:
        """This node's report: odometer, safety counts, final state, statistics."""
        v = self.robot.vehicle
        s = self.safety
        stats = self.transport.stats()
        stats["refused"] = dict(self.bus.refused)
        stats["wall_time"] = round(self.clock() - self._t_wall0, 3)
        stats["lost_at"] = {r: round(w, 6) for r, w in self._lost_at.items()}
        side = 2 * math.ceil(self.robot.sensor.range / self.world.resolution) + 1
        stats["looks"] = self.robot.looks
        if self.leader is not None and self.leader.hosted is not None:
            # how the mission planner's costs were answered while this node led
            stats["costs"] = dict(self.leader.hosted.counts)
        stats["raw_window_bytes"] = side * side  # one byte a cell of the sensor's window
        plain = json.loads(json.dumps(stats, default=str).replace("NaN", "null"))
        return NodeReport(
            self.name,
            max(0.0, self.mission_time() or 0.0),
            robot=self.name,
            exit=status,
            state=self.robot.state.value,
            pose=[float(x) for x in v.display_pose],
            distance=float(v.odometer),
            collisions=s.collisions,
            too_close=s.too_close,
            min_gap=s.min_gap if math.isfinite(s.min_gap) else None,
            stats=plain,
        )

    def _publish_report(self, status: int) -> None:
        self.bus.publish("report", self.report(status))


def _fit(v: Any) -> Any:
    """Event data with every string cut to what the wire takes (:data:`~grammps.intercom.wire.
    MAX_STR` bytes: a long mission text in an ``amended`` event ends in ``...``; the mission
    state carries it whole)."""
    if isinstance(v, str) and len(v.encode()) > MAX_STR:
        return v.encode()[: MAX_STR - 3].decode(errors="ignore") + "..."
    if isinstance(v, list):
        return [_fit(x) for x in v]
    if isinstance(v, dict):
        return {k: _fit(x) for k, x in v.items()}
    return v


def warm_kernels(scenario: SimScenario, robot: str | None = None) -> None:
    """Load (or compile, on a cold cache) every numba kernel a node of ``scenario`` runs: the
    path planners', the mission planner's, and one cycle of a throw-away twin of ``robot``
    (default: the first robot) off the network, for its sensor and navigator.

    A node calls it before it joins. ``grammps run --distributed`` calls it once before it
    starts the nodes, so that on a cold cache they load what it compiled instead of each
    compiling the same kernels at once (minutes on a small machine, past the start-up wait).
    """
    from grammps.paths import warmup as warm_paths
    from grammps.planner.whole import warmup as warm_planner

    warm_paths()
    warm_planner()
    sc = scenario
    name = robot if robot is not None else sc.robots[0].name
    known = start_map(sc)
    twin = make_robot(sc, name, 0, InProcessTransport(), known)
    twin.setup()
    twin.perceive(known.world.occupancy.astype(np.uint8), 0.0, np.zeros((0, 5)))
    twin.goal = next(iter(goal_positions(sc)), None)
    twin.state = RobotState.DRIVING if twin.goal is not None else RobotState.IDLE
    twin.tick(sc.sim.dt, sc.sim.dt)
    twin.shutdown()


def make_robot(
    scenario: SimScenario, robot: str, index: int, transport: Transport, known: StartMap
) -> Robot:
    """``robot`` of ``scenario`` as a node runs it: its vehicle, sensor and navigator, on
    ``transport``, starting from the map ``known`` (:func:`~grammps.sim.loop.start_map`)."""
    sc, p = scenario, scenario.sim
    spec = next(s for s in sc.robots if s.name == robot)
    ranges = [s.sensor_range for s in sc.robots]
    stop_distance = p.stop_distance or (max(ranges) + max(s.body[1] for s in sc.robots))
    return Robot(
        robot,
        index,
        default_vehicle(spec),
        Sensor(spec.sensor_range, math.radians(spec.sensor_fov)),
        navigator_factory(sc.parts)(spec),
        transport,
        known.prior_fine,
        known.world.origin,
        known.world.resolution,
        known.factor,
        stop_distance,
        goal_positions(sc),
        {g.name: g.tolerance or p.goal_tolerance for g in sc.goals},
    )


def install_signal_handlers(node: Node) -> None:
    """SIGTERM and SIGINT end the node cleanly (it leaves the network)."""

    def handler(signum: int, frame: object) -> None:
        node.stop()

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)
