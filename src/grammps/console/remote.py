"""The console for a distributed mission: :class:`RemoteSource` joins the robots' network as an
observer (``grammps console --connect EP``).

It listens like the run's recorder (:class:`~grammps.node.launch.Recorder`: poses, map
changes, mission states, events; no liveliness token, so it is never a member the leader
plans for) and turns what it hears into the same snapshots as
:class:`~grammps.console.source.InProcessSource`, so the same page and JSON API serve it. Its
commands travel to the leader as :class:`~grammps.intercom.messages.OperatorRequest` messages on
the ``operator`` topic, under the operator's name; the leader answers with an event naming the
request (``amended``, ``amendment_refused``, ``failed_by_operator``, ``request_refused``).

An amendment is first checked here against the scenario (its robots, its goals and those the
mission state says amendments brought) so that a typo gets the command line's whole message;
what only the leader can judge (a robot failed by now) comes back in its answer. A distributed
mission has no pause: the robots are real vehicles, each on its own clock.

Threading: one thread (the *listener*) delivers the transport, publishes requests and takes
snapshots; the server threads read snapshots under :attr:`RemoteSource.lock` and queue requests.
"""

from __future__ import annotations

import math
import queue
import secrets
import threading
import time
from collections.abc import Mapping
from typing import Any

from grammps.console.source import (
    CommandError,
    Point,
    PublishedState,
    encode,
    goal_states,
    map_body,
)
from grammps.errors import InputError
from grammps.intercom.messages import OperatorRequest
from grammps.intercom.wire import MAX_SEQ, WireError, check_name
from grammps.intercom.zenoh_transport import ZenohParams
from grammps.mission.ast import goals_of
from grammps.mission.parser import parse_mission
from grammps.node.launch import Recorder
from grammps.sim.scenario import SimScenario

__all__ = ["RemoteSource"]

#: the answers of the leader to an operator's request
_ANSWERS = ("amended", "amendment_refused", "failed_by_operator", "request_refused")


class RemoteSource(PublishedState):
    """A distributed mission, observed over Zenoh (a :class:`~grammps.console.source.LiveSource`).

    Parameters
    ----------
    scenario
        The scenario the nodes run (the same file: names, goals, world).
    transport
        The observer's session (mission id and endpoints of some nodes).
    operator
        The name requests are sent under (not a robot's name).
    update_rate
        Snapshots per wall second, at most.
    command_timeout
        Wall seconds to wait for the leader's answer to a request.
    """

    def __init__(
        self,
        scenario: SimScenario,
        transport: ZenohParams,
        *,
        operator: str = "operator",
        update_rate: float = 20.0,
        command_timeout: float = 10.0,
    ) -> None:
        try:
            check_name(operator, "name")
        except WireError as exc:
            raise InputError(f"--name {operator[:80]!r}: {exc.detail}") from None
        if operator in scenario.robot_names:
            raise InputError(
                f"--name {operator!r} is a robot of {scenario.name}; give the operator's own name"
            )
        self.scenario = scenario
        self.operator = operator
        self.update_period = 1.0 / update_rate
        self.command_timeout = command_timeout
        self.rec = Recorder(scenario, transport)
        self.lock = threading.Lock()
        self._changed = threading.Condition(self.lock)
        self._snapshot: dict[str, Any] = {
            "version": 0,
            "time": 0.0,
            "status": "waiting for the mission",
            "finished": False,
            "paused": False,
            "time_scale": None,
            "scenario": scenario.name,
        }
        self._map: dict[str, Any] = {"version": -1}
        self._events: list[str] = []
        self._heard = 0
        self._finished = False
        self._requests: queue.Queue[OperatorRequest] = queue.Queue()
        self._answers: dict[int, dict[str, Any]] = {}
        #: requests sent and not answered: number -> (the leader it went to, how many events
        #: had been heard when it was sent); an answer counts only from that leader, after that
        self._pending: dict[int, tuple[str | None, int]] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._in_mission_text: str | None = None
        self._in_mission_goals: set[str] = set()

    # -- life cycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Open the session and start listening (in a thread of its own).

        Raises
        ------
        grammps.intercom.zenoh_transport.TransportError
            The session cannot be opened.
        """
        self.rec.setup()
        self._thread = threading.Thread(target=self._listen, name="console-listener", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop listening and leave the network."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.rec.shutdown()

    def _listen(self) -> None:
        next_snap = 0.0
        while not self._stop.is_set():
            self.rec.tick(0.02)
            while True:
                try:
                    req = self._requests.get_nowait()
                except queue.Empty:
                    break
                state = self.rec.state
                with self.lock:
                    self._pending[req.request] = (
                        state.leader if state is not None else None,
                        len(self.rec.events),
                    )
                self.rec.transport.publish("operator", req)
            self._take_events()
            now = time.monotonic()
            if now >= next_snap:
                next_snap = max(next_snap + self.update_period, now)
                self._take_snapshot()

    # -- the LiveSource protocol (any thread; the read side: PublishedState) -----------------

    def amend(self, mission: str, goals: Mapping[str, Point]) -> Mapping[str, Any]:
        """Check the amendment here, send it to the leader and wait for its answer; the new
        plan (as far as the next mission state tells it)."""
        new = {str(k): (float(v[0]), float(v[1])) for k, v in goals.items()}
        state = self.rec.state
        known = dict(self.rec.ctx.goals)
        if state is not None:
            known.update({g: (float(x[0]), float(x[1])) for g, x in state.added_goals.items()})
        for g, xy in new.items():
            check_name(g, "goal name")
            if g in known and known[g] != xy:
                raise InputError(
                    f"goal {g} is at {list(known[g])}; an amendment cannot move it to {list(xy)}"
                )
        parse_mission(
            mission,
            robots=self.scenario.robot_names,
            goals=[*known, *new],
            source="<mission>",
        )
        answer = self._request("amend", mission=mission, goals={g: list(p) for g, p in new.items()})
        if answer["event"] != "amended":
            raise InputError(str(answer.get("error", "the leader refused the amendment")))
        return self._plan_body()

    def pause(self) -> None:
        """A distributed mission has no pause."""
        raise CommandError(
            "a distributed mission cannot be paused: each robot runs on its own clock "
            "(amend the mission, or fail a robot, instead)",
            status=409,
        )

    def resume(self) -> None:
        """A distributed mission has no pause."""
        self.pause()

    def fail(self, robot: str) -> None:
        """Ask the leader to fail ``robot`` where it stands."""
        names = self.scenario.robot_names
        if robot not in names:
            raise CommandError(f"no robot {robot!r}; the robots are {', '.join(names)}", status=404)
        answer = self._request("fail", robot=robot)
        if answer["event"] != "failed_by_operator":
            raise CommandError(str(answer.get("error", "the leader refused")), status=409)

    # -- requests ----------------------------------------------------------------------------

    def _request(self, action: str, **fields: Any) -> dict[str, Any]:
        if self.finished:
            raise CommandError("the mission is over", status=409)
        state = self.rec.state
        if state is None or state.status != "running":
            raise CommandError("the mission has not started yet", status=409)
        # unguessable: no member can answer a request before it is made
        n = secrets.randbelow(MAX_SEQ) + 1
        t = float(self.rec.mission_time() or 0.0)
        self._requests.put(OperatorRequest(self.operator, t, request=n, action=action, **fields))
        deadline = time.monotonic() + self.command_timeout
        with self._changed:
            self._changed.wait_for(
                lambda: n in self._answers, max(0.0, deadline - time.monotonic())
            )
            answer = self._answers.pop(n, None)
            self._pending.pop(n, None)
        if answer is None:
            raise CommandError(
                f"no answer from the leader within {self.command_timeout:g} s", status=504
            )
        # let the mission state that follows the answer in before the plan is read
        self.wait(int(self.snapshot()["version"]) + 1, 1.0)
        return answer

    # -- snapshots (the listener thread) --------------------------------------------------------

    def _take_events(self) -> None:
        evs = self.rec.events
        if len(evs) == self._heard:
            return
        first = self._heard
        fresh = evs[first:]
        self._heard = len(evs)
        with self._changed:
            for i, e in enumerate(fresh, start=first):
                self._events.append(encode(e))
                n = e.get("request")
                if (
                    e.get("event") in _ANSWERS
                    and e.get("operator") == self.operator
                    and isinstance(n, int)
                    and n in self._pending
                ):
                    leader, mark = self._pending[n]
                    if e.get("node") == leader and i >= mark:
                        self._answers[n] = dict(e)  # the leader's, after the request
            self._changed.notify_all()

    def _plan_body(self) -> dict[str, Any]:
        s = self.rec.state
        return {
            "time": _num(self.rec.mission_time() or 0.0),
            "routes": {r: list(v) for r, v in (s.plan.items() if s else ())},
            "assigned": dict(s.assigned) if s else {},
            "cost": None if s is None or s.cost is None else _num(s.cost),
            "optimal": False,
            "unreachable": list(s.unreachable) if s else [],
            "replans": s.replans if s else 0,
            "mission": (s.remaining or None) if s else None,
        }

    def _take_snapshot(self) -> None:
        rec, ctx = self.rec, self.rec.ctx
        s = rec.state
        plan = self._plan_body()
        failed = set(s.failed) if s is not None else set()
        robots: dict[str, Any] = {}
        for r in ctx.order:
            spec = ctx.specs[r]
            p = rec.poses.get(r)
            x, y, h = (p.x, p.y, p.heading) if p is not None else (
                spec.position[0], spec.position[1], math.radians(spec.heading)
            )  # fmt: skip
            route = plan["routes"].get(r, [])
            rep = rec.reports.get(r)
            state = (
                "failed"
                if r in failed
                else rep.state
                if rep is not None
                else "driving"
                if p is not None and p.moving
                else "idle"
            )
            robots[r] = {
                "pose": [_num(x), _num(y)],
                "heading": _num(math.degrees(h)),
                "state": state,
                "goal": None if r in failed else plan["assigned"].get(r),
                "route": route,
                "etas": [None] * len(route),
                "eta": None,
                "path": [],
                "kind": spec.kind,
                "body": [float(spec.body[0]), float(spec.body[1])],
                "sensor_range": float(spec.sensor_range),
                "sensor_fov": float(spec.sensor_fov),
                "distance": _num(rep.distance) if rep is not None else None,
            }
        goals = self._goal_states()
        shared = rec.shared
        map_version = int(shared.updates)
        new_map = None
        if map_version != int(self._map.get("version", -1)):
            new_map = map_body(shared, map_version)
        world = rec.known.world
        rows, cols = world.shape
        status = "waiting for the mission" if s is None else s.status
        finished = s is not None and s.status in ("complete", "incomplete")
        snap = {
            "time": _num(rec.mission_time() or 0.0),
            "paused": False,
            "status": status,
            "finished": finished,
            "time_scale": s.scale if s is not None else None,
            "scenario": ctx.scenario.name,
            "world": {
                "origin": [float(world.origin[0]), float(world.origin[1])],
                "size": [float(cols * world.resolution), float(rows * world.resolution)],
            },
            "map_version": map_version,
            "robots": robots,
            "goals": goals,
            "plan": {k: plan[k] for k in ("cost", "optimal", "unreachable", "replans")},
            "mission": plan["mission"],
            "failed": sorted(failed),
            "amendments": sum(1 for e in rec.events if e.get("event") == "amended"),
            "leader": s.leader if s is not None else None,
        }
        self._publish(snap, new_map, finished)

    def _goal_states(self) -> dict[str, Any]:
        s = self.rec.state
        goals = dict(self.rec.ctx.goals)
        if s is not None:
            goals.update({g: (float(x[0]), float(x[1])) for g, x in s.added_goals.items()})
        running = s is None or s.status == "running"
        planned = {g for rt in (s.plan.values() if s else ()) for g in rt}
        if running:  # the final state leaves a robot's last goal assigned: it is reached
            planned |= {g for g in (s.assigned.values() if s else ()) if g is not None}
        return goal_states(
            goals,
            unreachable=set(s.unreachable) if s else set(),
            planned=planned,
            reached={str(v[1]): (str(v[0]), float(v[2])) for v in (s.visits if s else [])},
            in_mission=self._in_mission(s) if running else set(),
        )

    def _in_mission(self, s: Any) -> set[str]:
        """The goals the remaining mission names (the scenario's mission before any state)."""
        text = (s.remaining if s is not None and s.remaining else "") or (
            self.scenario.mission or ""
        )
        if text != self._in_mission_text:
            goals = [*self.rec.ctx.goals, *(s.added_goals if s is not None else ())]
            try:
                named = set(goals_of(parse_mission(text, robots=self.scenario.robot_names,
                                                   goals=goals)))  # fmt: skip
            except InputError:
                named = set(goals)
            self._in_mission_text, self._in_mission_goals = text, named
        return self._in_mission_goals


def _num(x: float | None) -> float | None:
    """A finite number rounded for the page (None for none)."""
    if x is None or not math.isfinite(float(x)):
        return None
    return round(float(x), 3)
