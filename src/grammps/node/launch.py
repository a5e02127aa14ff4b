"""A whole team on loopback: one ``grammps node`` process per robot, and the run's result
gathered from what went over the network (``grammps run --distributed``).

:class:`Team` starts the processes (free ports on ``127.0.0.1``, a topology) and can signal
one of them (the failure tests); :class:`Recorder` joins the mission as a listener (no token,
publishes nothing) and builds a :class:`~grammps.sim.result.RunResult` from the poses, map
changes, events, mission states and node reports it heard; :func:`run_team` does both.

Topologies: ``full`` — every node a Zenoh peer connected to every other; ``ring`` — every node
a Zenoh router linked to its two neighbours only (routers forward, so everything still reaches
everyone; the recorder is a client of any of them).
"""

from __future__ import annotations

import itertools
import math
import os
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grammps.errors import InputError
from grammps.intercom.messages import (
    ClearFootprint,
    MapUpdate,
    Message,
    MissionState,
    NodeEvent,
    NodeReport,
    Pose,
)
from grammps.intercom.zenoh_transport import TransportError, ZenohParams, ZenohTransport
from grammps.node.bus import NodeBus
from grammps.node.mission import ABOUT_OTHERS, MEMBER_EVENTS, LeaderWitness, MissionContext
from grammps.node.runtime import warm_kernels
from grammps.sim.loop import start_map
from grammps.sim.result import Frame, RobotRecord, RunResult, RunSummary, WorldRecord
from grammps.sim.scenario import ObstacleEvent, SimScenario, resolve_scenario

__all__ = ["TOPOLOGIES", "Recorder", "Team", "TeamParams", "free_ports", "links", "run_team"]

#: the topologies a team can be started in
TOPOLOGIES = ("full", "ring")


def free_ports(n: int, host: str = "127.0.0.1") -> list[int]:
    """``n`` TCP ports free on ``host`` now (the system's choice)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind((host, 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def links(n: int, topology: str) -> list[list[int]]:
    """For each of ``n`` nodes, the nodes it connects to.

    >>> links(3, "full")
    [[], [0], [0, 1]]
    >>> links(4, "ring")
    [[1], [2], [3], [0]]
    """
    if topology == "full":
        return [list(range(i)) for i in range(n)]
    if topology == "ring":
        if n <= 2:
            return [[], [0]][:n]
        return [[(i + 1) % n] for i in range(n)]
    raise InputError(f"--topology {topology!r}: one of {', '.join(TOPOLOGIES)}")


@dataclass(frozen=True)
class TeamParams:
    """How a team is started.

    Parameters
    ----------
    scenario
        The scenario argument every node gets (a file or a shipped name).
    topology
        ``full`` or ``ring``.
    time_scale
        Mission seconds per wall second.
    mission
        The mission id (default: a fresh random one).
    seed, fast
        Passed to every node (``--seed``, ``--fast``).
    lease_ms
        The liveliness lease.
    extra
        Per robot, more command-line arguments for its node.
    skip
        Robots not started here (external robots that join by themselves).
    host
        The address every node listens on.
    secure
        A fleet directory (:mod:`grammps.security`): TLS endpoints with mutual
        authentication and the scenario's access control; each node gets ``--secure`` and its
        robot's certificate, the recorder the observer certificate ``recorder``. What is
        missing is issued into it by :func:`run_team` (:func:`~grammps.security.acl.prepare_team`).
    """

    scenario: str
    topology: str = "full"
    time_scale: float = 4.0
    mission: str = ""
    seed: int | None = None
    fast: bool = False
    lease_ms: int = 2000
    extra: dict[str, tuple[str, ...]] = field(default_factory=dict)
    skip: frozenset[str] = frozenset()
    host: str = "127.0.0.1"
    secure: str | None = None

    def __post_init__(self) -> None:
        if self.topology not in TOPOLOGIES:
            raise InputError(f"--topology {self.topology!r}: one of {', '.join(TOPOLOGIES)}")
        if not (isinstance(self.time_scale, int | float) and 1e-3 <= self.time_scale <= 1e3):
            raise InputError(f"--time-scale must be in [0.001, 1000], got {self.time_scale!r}")


class Team:
    """The node processes of one mission on loopback.

    Parameters
    ----------
    order
        The robots, in the scenario's order.
    params
        How to start them.
    logs
        A folder for each node's stdout and stderr (default: a new temporary folder).
    """

    def __init__(self, order: Sequence[str], params: TeamParams, logs: Path | None = None) -> None:
        self.order = list(order)
        self.params = params
        self.mission = params.mission or f"run-{os.getpid()}-{secrets.token_hex(4)}"
        ports = free_ports(len(self.order), params.host)
        scheme = "tcp" if params.secure is None else "tls"
        self.endpoints = {
            r: f"{scheme}/{params.host}:{p}" for r, p in zip(self.order, ports, strict=True)
        }
        self.logs = logs or Path(tempfile.mkdtemp(prefix="grammps-team-"))
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._files: list[Any] = []

    @property
    def mode(self) -> str:
        """The nodes' Zenoh mode."""
        return "peer" if self.params.topology == "full" else "router"

    def command(self, robot: str) -> list[str]:
        """The command line of ``robot``'s node."""
        p = self.params
        i = self.order.index(robot)
        cmd = [sys.executable, "-m", "grammps", "node", p.scenario, "--robot", robot]
        cmd += ["--mission", self.mission, "--listen", self.endpoints[robot]]
        for j in links(len(self.order), p.topology)[i]:
            cmd += ["--connect", self.endpoints[self.order[j]]]
        cmd += ["--mode", self.mode, "--lease-ms", str(p.lease_ms)]
        cmd += ["--time-scale", repr(float(p.time_scale))]
        if p.seed is not None:
            cmd += ["--seed", str(p.seed)]
        if p.fast:
            cmd.append("--fast")
        if p.secure is not None:
            cmd += ["--secure", p.secure]
        cmd += list(p.extra.get(robot, ()))
        return cmd

    def start(self) -> None:
        """Start every node (but the skipped ones), after loading the kernels here: on a cold
        cache the nodes then load what this process compiled instead of each compiling the
        same at once, past the start-up wait (:func:`~grammps.node.runtime.warm_kernels`;
        a fraction of a second when the cache is warm)."""
        warm_kernels(SimScenario.load(resolve_scenario(self.params.scenario)))
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        for r in self.order:
            if r in self.params.skip:
                continue
            out = (self.logs / f"{r}.log").open("wb")
            self._files.append(out)
            self.procs[r] = subprocess.Popen(
                self.command(r), stdout=out, stderr=subprocess.STDOUT, env=env
            )

    def signal(self, robot: str, sig: int) -> None:
        """Send ``sig`` to ``robot``'s node."""
        self.procs[robot].send_signal(sig)

    def running(self) -> list[str]:
        """The robots whose nodes still run."""
        return [r for r, p in self.procs.items() if p.poll() is None]

    def exit_codes(self) -> dict[str, int | None]:
        """Each node's exit status (None: still running)."""
        return {r: p.poll() for r, p in self.procs.items()}

    def log(self, robot: str) -> str:
        """What ``robot``'s node printed."""
        try:
            return (self.logs / f"{robot}.log").read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""

    def stop(self, grace: float = 3.0) -> None:
        """End every node still running: SIGCONT and SIGTERM, then SIGKILL after ``grace``."""
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGCONT)
                    p.terminate()
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + grace
        for p in self.procs.values():
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for f in self._files:
            f.close()
        self._files.clear()


#: wall seconds a leader's kind of event from a member not believed to lead is held, in case
#: that member is about to be (its predecessor's token not gone here yet)
HOLD_EVENTS = 10.0


class Recorder:
    """Listens to a mission and builds its result (a listener: no token, no publications).

    Parameters
    ----------
    scenario
        The scenario the team runs.
    transport
        Its session's parameters (``connect`` to the nodes).
    clock
        Wall clock.
    """

    def __init__(
        self,
        scenario: SimScenario,
        transport: ZenohParams,
        *,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.ctx = MissionContext.of(scenario)
        self.clock = clock
        self.transport = ZenohTransport(transport)
        self.bus = NodeBus(self.transport, self.ctx.order, self.ctx.goals)
        known = start_map(scenario)
        self.known = known
        self.shared = known.shared
        self.state: MissionState | None = None
        self.states: list[MissionState] = []
        #: whom this listener believes leads (no member can make it believe so alone)
        self.witness = LeaderWitness(self.ctx.order)
        #: the leader's kind of events from a member not (yet) believed to lead, by sender:
        #: (wall time heard, event); released when it is believed (a new leader's events may
        #: come before its predecessor's token has gone here), dropped after HOLD_EVENTS
        self._held: dict[str, deque[tuple[float, dict[str, Any]]]] = defaultdict(
            lambda: deque(maxlen=1024)
        )
        #: what this listener refused, by reason (the nodes' ``refused`` counts theirs)
        self.refused: dict[str, int] = defaultdict(int)
        self.poses: dict[str, Pose] = {}
        self.tracks: dict[str, list[tuple[float, float, float, float]]] = {
            r: [(0.0, s.position[0], s.position[1], math.radians(s.heading))]
            for r, s in self.ctx.specs.items()
        }
        self.events: list[dict[str, Any]] = []
        self.reports: dict[str, NodeReport] = {}
        self.frames: list[Frame] = []
        self.map_bytes = 0
        self._next_frame = 0.0
        self._wall0 = clock()

        self.bus.subscribe("pose", self._on_pose)
        self.bus.subscribe("map", self._on_map)
        self.bus.subscribe("state", self._on_state)
        self.bus.subscribe("events", self._on_event)
        self.bus.subscribe("report", self._on_report)
        # who is alive (no token of its own): a state is taken from the leader only
        self.transport.watch_alive(lambda robot: None, self.witness.forget)

    def setup(self) -> None:
        """Open the session (again after a failed attempt)."""
        self.transport.setup()

    def shutdown(self) -> None:
        """Close the session."""
        self.transport.shutdown()

    def mission_time(self) -> float | None:
        """Mission seconds now (None: not started)."""
        s = self.state
        if s is None or s.status == "starting":
            return None
        return max(0.0, (self.clock() - s.start) * s.scale)

    def _on_pose(self, m: Message) -> None:
        assert isinstance(m, Pose)
        self.poses[m.sender] = m
        self.tracks[m.sender].append((m.time, m.x, m.y, m.heading))

    def _on_map(self, m: Message) -> None:
        if isinstance(m, MapUpdate):
            self.shared.apply(m)
        elif isinstance(m, ClearFootprint):
            self.shared.clear(m)

    def _on_state(self, m: Message) -> None:
        assert isinstance(m, MissionState)
        self.witness.heard(m, self.clock())
        self._follow()

    def _follow(self) -> None:
        """Follow the newest state of the robot the witness believes leads (kept while it
        believes nobody: between a leader's end and the next, after the mission). A state
        that ends the mission is final: when its leader has left, the robot after it in the
        order (or a stolen certificate in its name, lingering) cannot take the mission back."""
        if self.over():
            return
        st = self.witness.state(self.transport.alive(), self.transport.changed_at, self.clock())
        if st is None or st is self.state:
            return
        was = self.state.leader if self.state is not None else None
        self.state = st
        self.states.append(st)
        if st.leader != was:
            self._release(st.leader)

    @property
    def held_events(self) -> int:
        """The leader's kind of events held from members not believed to lead (yet)."""
        return sum(len(q) for q in self._held.values())

    def _release(self, leader: str) -> None:
        """Record the held events of ``leader`` that are recent enough; drop the rest."""
        now = self.clock()
        for sender, held in self._held.items():
            keep = sender == leader
            while held:
                heard, e = held.popleft()
                if keep and now - heard <= HOLD_EVENTS:
                    self.events.append(e)
                else:
                    self.refused["not-leader"] += 1

    def _on_event(self, m: Message) -> None:
        assert isinstance(m, NodeEvent)
        data = dict(m.data)
        for k in ("event", "node"):  # the event's name and its real sender are not data
            if data.pop(k, None) is not None:
                self.refused[f"event-field:{k}"] += 1
        e: dict[str, Any] = {"event": m.event, **data, "node": m.sender}
        e.setdefault("time", round(m.time, 3))
        if m.event in MEMBER_EVENTS:
            about = e.get("robot")
            if about is not None and about != m.sender and m.event not in ABOUT_OTHERS:
                self.refused["event-robot"] += 1  # a member logs only its own robot's events
                return
            self.events.append(e)
        elif self.state is not None and m.sender == self.state.leader:
            self.events.append(e)
        else:
            self._held[m.sender].append((self.clock(), e))

    def _on_report(self, m: Message) -> None:
        assert isinstance(m, NodeReport)
        self.reports[m.robot] = m

    def tick(self, timeout: float = 0.05) -> None:
        """Deliver what arrived; follow the leader; take a frame when one is due."""
        self.transport.wait(timeout)
        self.transport.deliver()
        self._follow()  # a member falls silent, a token goes: the believed leader changes
        now = self.clock()
        for held in self._held.values():
            while held and now - held[0][0] > HOLD_EVENTS:
                held.popleft()
                self.refused["not-leader"] += 1
        t = self.mission_time()
        if t is not None and t >= self._next_frame:
            self._frame(t)

    def over(self) -> bool:
        """Whether the mission state says the mission ended."""
        return self.state is not None and self.state.status in ("complete", "incomplete")

    def _discovered(self) -> npt_bool:
        f = self.known.factor
        coarse = self.shared.raw.astype(bool)
        fine = np.kron(coarse, np.ones((f, f), dtype=bool))
        rows, cols = self.known.world.shape
        truth = self._truth_at(self.mission_time() or 0.0)
        out: npt_bool = fine[:rows, :cols] & truth
        return out

    def _truth_at(self, t: float) -> npt_bool:
        world = self.known.world
        occ = world.occupancy.copy()
        for ev in self.ctx.scenario.events:
            if isinstance(ev, ObstacleEvent) and ev.at <= t:
                from grammps.sim.world import rasterize

                rasterize(ev.shape, occ, world.origin, world.resolution)
        out: npt_bool = occ.astype(bool)
        return out

    def _frame(self, t: float) -> None:
        self._next_frame = t + self.ctx.params.frame_period
        s = self.state
        failed = set(s.failed) if s is not None else set()
        self.frames.append(
            Frame(
                time=t,
                poses={r: (p.x, p.y, p.heading) for r, p in self.poses.items()},
                states={
                    r: ("failed" if r in failed else "driving" if p.moving else "idle")
                    for r, p in self.poses.items()
                },
                routes={k: list(v) for k, v in (s.plan.items() if s else ())},
                known=self._discovered(),
                reached=frozenset(str(v[1]) for v in (s.visits if s else [])),
            )
        )

    def result(self, topology: str = "full") -> RunResult:
        """The run's result from what was heard."""
        ctx, sc = self.ctx, self.ctx.scenario
        s = self.state
        completed = s is not None and s.status == "complete"
        end = s.end_time if s is not None and s.end_time is not None else self.mission_time()
        end = end or 0.0
        counts: dict[str, int] = {}
        self.events.sort(key=lambda e: float(e.get("time", 0.0)))
        for e in self.events:
            counts[str(e["event"])] = counts.get(str(e["event"]), 0) + 1
        leaders = [list(x) for x in (s.leaders if s is not None else [])]
        changes = [
            {"time": float(b[1]), "from": str(a[0]), "to": str(b[0])}
            for a, b in itertools.pairwise(leaders)
        ]
        reps = self.reports
        gaps = [r.min_gap for r in reps.values() if r.min_gap is not None]
        nodes = {r: _node_summary(rep.stats, rep.exit) for r, rep in sorted(reps.items())}
        summary: dict[str, Any] = {
            "scenario": sc.name,
            "completed": completed,
            "mission_time": round(end, 3),
            "goals_reached": [
                {"goal": str(v[1]), "robot": str(v[0]), "time": float(v[2])}
                for v in (s.visits if s is not None else [])
            ],
            "distance": {r: round(reps[r].distance, 3) if r in reps else None for r in ctx.order},
            "failed_robots": sorted(s.failed) if s is not None else [],
            "unreachable": list(s.unreachable) if s is not None and not completed else [],
            "replans": s.replans if s is not None else 0,
            "mission": sc.mission,
            "metric": ctx.metric.name,
            "seed": sc.seed,
            "sim_time": round(self.mission_time() or 0.0, 3),
            "wall_time": round(self.clock() - self._wall0, 3),
            "collisions": sum(r.collisions for r in reps.values()),
            "too_close": sum(r.too_close for r in reps.values()),
            "min_gap": round(min(gaps), 3) if gaps else None,
            "event_counts": counts,
            "distributed": {
                "topology": topology,
                "mission_id": self.transport.params.mission,
                "time_scale": s.scale if s is not None else None,
                "term": s.term if s is not None else 0,
                "revision": s.revision if s is not None else 0,
                "leaders": leaders,
                "nodes": nodes,
                "missing_reports": [r for r in ctx.order if r not in reps],
                # what this listener refused, by reason: events with a sender's field in
                # their data, of another robot, of a leader's kind from one not leading
                "recorder_refused": dict(self.refused),
            },
            "leader_changes": changes,
            "amendments": [
                {
                    "time": float(e.get("time", 0.0)),
                    "mission": str(e.get("mission", "")),
                    "before": e.get("before"),
                    "operator": e.get("operator"),
                    "goals": sorted(
                        str(g["name"])
                        for g in e.get("goals") or []
                        if isinstance(g, dict) and g.get("name") not in ctx.goals
                    ),
                }
                for e in self.events
                if e.get("event") == "amended"
            ],
        }
        truth = self._truth_at(end)
        world = WorldRecord(
            truth=truth,
            origin=self.known.world.origin,
            resolution=self.known.world.resolution,
            polygons=[list(p) for p in self.known.world.polygons],
            known=self.shared.raw.astype(bool),
            discovered=self._discovered(),
            prior=self.known.prior_coarse.copy(),
            map_resolution=ctx.params.map_resolution,
        )
        robots = [
            RobotRecord(r, sp.kind, sp.body[0], sp.body[1], sp.sensor_range, sp.sensor_fov)
            for r, sp in ((r, ctx.specs[r]) for r in ctx.order)
        ]
        final = {
            r: (tuple(reps[r].pose) if r in reps and len(reps[r].pose) == 3 else None)
            for r in ctx.order
        }
        poses: dict[str, tuple[float, float, float]] = {}
        for r in ctx.order:
            f = final[r]
            if f is not None:
                poses[r] = (float(f[0]), float(f[1]), float(f[2]))
            else:
                tr = self.tracks[r][-1]
                poses[r] = (tr[1], tr[2], tr[3])
        states = {
            r: (
                "failed"
                if s is not None and r in s.failed
                else (reps[r].state if r in reps else "lost")
            )
            for r in ctx.order
        }
        return RunResult(
            scenario=sc.name,
            description=sc.description or "",
            summary=RunSummary.from_dict(summary),
            events=list(self.events),
            robots=robots,
            goals={
                **ctx.goals,
                **{
                    g: (float(xy[0]), float(xy[1]))
                    for g, xy in (s.added_goals.items() if s is not None else ())
                },
            },
            world=world,
            tracks={k: np.array(sorted(v)) for k, v in self.tracks.items()},
            routes={k: list(v) for k, v in (s.plan.items() if s is not None else ())},
            paths={},
            final_poses=poses,
            states=states,
            frames=list(self.frames),
            timing={},
            sim_time=self.mission_time() or 0.0,
            wall_time=self.clock() - self._wall0,
        )


npt_bool = Any  # a boolean array (kept loose: numpy's typing of kron is not precise)


def _node_summary(stats: dict[str, Any], exit_status: int) -> dict[str, Any]:
    """A node's statistics as the summary shows them: per topic messages and bytes sent and
    received, rates, latency p50/p99 (ms), drops; for the last leader, how its mission
    planner's costs were answered (``costs``: from hosts' ``table``s, its ``own`` planners,
    goals ``taken:<host>``)."""
    wall = float(stats.get("wall_time") or 0.0) or 1.0
    sent = stats.get("sent", {})
    received = stats.get("received", {})

    def total(d: dict[str, Any], key: str) -> int:
        return int(sum(int(v.get(key, 0)) for v in d.values()))

    lat: dict[str, dict[str, Any]] = stats.get("latency", {})
    worst: dict[str, float] = {}
    for k in ("p50", "p99"):
        vals = [float(v[k]) for v in lat.values() if v.get(k) is not None]
        if vals:
            worst[k] = round(1000 * max(vals), 3)
    return {
        "exit": exit_status,
        "wall_time": wall,
        "sent_messages": total(sent, "messages"),
        "sent_bytes": total(sent, "bytes"),
        "received_messages": total(received, "messages"),
        "received_bytes": total(received, "bytes"),
        "sent_per_s": round(total(sent, "messages") / wall, 2),
        "sent_bytes_per_s": round(total(sent, "bytes") / wall, 1),
        "latency_ms": {
            t: {k: (None if v.get(k) is None else round(1000 * v[k], 3)) for k in ("p50", "p99")}
            for t, v in lat.items()
        },
        "latency_worst_ms": worst,
        "latency_all_ms": {
            k: (None if v is None else (v if k == "count" else round(1000 * v, 3)))
            for k, v in stats.get("latency_all", {}).items()
        },
        "dropped": dict(stats.get("dropped", {})),
        "refused": dict(stats.get("refused", {})),
        "recovery": dict(stats.get("recovery", {})),
        "costs": dict(stats.get("costs", {})),
        "map_bytes": int(sent.get("map", {}).get("bytes", 0)),
        "raw_bytes": int(stats.get("looks", 0)) * int(stats.get("raw_window_bytes", 0)),
    }


def run_team(
    scenario: SimScenario,
    params: TeamParams,
    *,
    timeout: float | None = None,
    on_tick: Callable[[Team, Recorder], None] | None = None,
    on_compiling: Callable[[], None] | None = None,
) -> tuple[RunResult, dict[str, int | None], Team]:
    """Start a team, listen to it until every node has ended, and return the result, each
    node's exit status and the (stopped) team.

    The kernels are loaded here first (:func:`~grammps.node.runtime.warm_kernels`), so that
    on a cold cache the nodes load what this process compiled instead of each compiling the
    same at once; ``on_compiling`` is called (from a timer thread) when that takes more than a
    second.

    Raises
    ------
    InputError
        A node refused its input (exit status 2): its message.
    """
    ctx = MissionContext.of(scenario)
    timer = threading.Timer(1.0, on_compiling) if on_compiling is not None else None
    if timer is not None:
        timer.daemon = True
        timer.start()
    try:
        warm_kernels(scenario)
    finally:
        if timer is not None:
            timer.cancel()
    team = Team(ctx.order, params)
    eps = tuple(team.endpoints[r] for r in ctx.order)
    mode = "peer" if params.topology == "full" else "client"
    rec = Recorder(
        scenario,
        ZenohParams(
            team.mission,
            connect=eps,
            mode=mode,
            lease_ms=params.lease_ms,
            **_recorder_security(params, team.mission, ctx.order),
        ),
    )
    limit = timeout
    if limit is None:
        limit = 120.0 + ctx.params.max_time / params.time_scale
    deadline = time.monotonic() + limit
    try:
        if mode == "peer":
            rec.setup()  # a peer's session opens before the others are up
        team.start()
        ended_at: float | None = None
        while time.monotonic() < deadline:
            if not rec.transport.is_open:
                _open_when_up(rec, team)
                continue
            rec.tick()
            if on_tick is not None:
                on_tick(team, rec)
            codes = team.exit_codes()
            bad = [r for r, c in codes.items() if c == 2]
            if bad:
                raise InputError(_last_line(team.log(bad[0])) or f"node {bad[0]} refused its input")
            if all(c is not None for c in codes.values()):
                ended_at = ended_at if ended_at is not None else time.monotonic()
                if time.monotonic() - ended_at > 0.3:
                    break
        for _ in range(5):
            rec.tick(0.02)
        return rec.result(params.topology), team.exit_codes(), team
    finally:
        team.stop()
        rec.shutdown()


def _recorder_security(params: TeamParams, mission: str, order: Sequence[str]) -> dict[str, Any]:
    """The recorder's ``tls``, ``access_control`` and ``auth`` for a secure team (issuing what
    the fleet directory lacks), none for a plain one."""
    if params.secure is None:
        return {}
    from grammps.security.acl import OBSERVER, prepare_team, secure_transport

    prepare_team(params.secure, order, OBSERVER)
    return secure_transport(
        params.secure, OBSERVER, "observer", mission, list(order),
        forwarding=params.topology == "ring", lease_ms=params.lease_ms,
    )  # fmt: skip


def _open_when_up(rec: Recorder, team: Team) -> None:
    """Open a client recorder's session once some node listens (a client's session cannot
    open before)."""
    try:
        rec.setup()
    except TransportError:
        if not team.running():
            raise InputError("every node ended before the mission started") from None
        time.sleep(0.2)


def _last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    if not lines:
        return ""
    last = lines[-1]
    return last.split(": ", 1)[1] if last.startswith("grammps node") and ": " in last else last
