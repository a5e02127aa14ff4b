"""A stolen robot certificate (R2's, with its key: it signs as R2) next to a secure team of real
node processes: it steers no other robot, cannot make the nodes or an operator's console that
joins mid-mission believe that it leads, cannot answer the operator's requests, cannot log
events in another robot's name; on the ring it cannot forge another member's messages at all.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Any

import zenoh
from _secure_fleet import OPERATOR, Tally, free_port, make_fleet, raw_config

from grammps.cli.node_cmd import load_scenario
from grammps.console.remote import RemoteSource
from grammps.intercom.auth import signed_bytes
from grammps.intercom.messages import (
    ArcSet,
    GoalArrival,
    Message,
    MissionState,
    NodeEvent,
    Votes,
)
from grammps.intercom.transport import InProcessTransport
from grammps.intercom.wire import encode
from grammps.intercom.zenoh_transport import ZenohParams
from grammps.node.launch import Recorder, Team, TeamParams, run_team
from grammps.node.runtime import make_robot
from grammps.security.acl import secure_transport, tls_files
from grammps.security.signing import fleet_authenticity
from grammps.sim.loop import start_map
from grammps.sim.scenario import resolve_scenario

ROBOTS = ["R1", "R2"]  # two-cars' robots (the fleet directory holds R3 too: unused)


class _Thief:
    """Raw Zenoh sessions holding R2's certificate, signing as R2 (what a stolen R2 can do)."""

    def __init__(
        self,
        fleet: Path,
        mission: str,
        endpoints: list[str],
        arcs: ArcSet | None = None,
        listen: str = "",
    ) -> None:
        self.mission = mission
        self.auth = fleet_authenticity(fleet, "R2", "robot", ROBOTS)
        tls = tls_files(fleet, "R2")
        if listen:  # one session, linked to every node, that others (a console) may join
            self.sessions = [zenoh.open(raw_config(endpoints, tls, listen=listen))]
        else:
            self.sessions = [zenoh.open(raw_config(ep, tls)) for ep in endpoints]
        self.run = time.time_ns()
        self.seq: dict[str, int] = {}
        self.arcs = arcs  # R1's arc set: the scenario's (what R1 announces)
        self.sent: dict[str, int] = {}

    def put(self, topic: str, m: Message, *, as_key: str = "R2", sign: bool = True) -> None:
        n = self.seq[topic] = self.seq.get(topic, 0) + 1
        body = encode(m, seq=n, run=self.run, stamp=time.time())
        att = self.auth.sign(signed_bytes(self.mission, topic, body)) if sign else None
        for s in self.sessions:
            s.put(f"grammps/{self.mission}/from/{as_key}/{topic}", body, attachment=att)
        self.sent[topic] = self.sent.get(topic, 0) + 1

    def close(self) -> None:
        for s in self.sessions:
            s.close()  # type: ignore[no-untyped-call]


def _attacked(
    sc: Any, fleet: Path, attack: Any, box: dict[str, Any], **params: Any
) -> tuple[Any, dict[str, int | None], Team]:
    """Run two-cars as a secure team with ``attack`` at every tick of the listener; the thief
    it makes (``box["thief"]``) is closed when the team has ended, whatever happens."""
    team_params = TeamParams(
        str(resolve_scenario("two-cars")), fast=True, secure=str(fleet), **params
    )
    try:
        return run_team(sc, team_params, timeout=150.0, on_tick=attack)
    finally:
        if box.get("thief") is not None:
            box["thief"].close()


def _arcs_of(sc: Any, robot: str) -> ArcSet:
    """The arc set ``robot`` announces (its twin's, built from the scenario as a node does)."""
    bus = InProcessTransport()
    got: list[Message] = []
    bus.subscribe("arcs", got.append)
    twin = make_robot(sc, robot, 0, bus, start_map(sc))
    twin.setup()
    bus.deliver()
    twin.shutdown()
    arcs = got[0]
    assert isinstance(arcs, ArcSet)
    return arcs


def _votes_away(arcs: ArcSet, pose: tuple[float, float, float], goal: tuple[float, float]) -> list:
    """Votes favouring the arcs that end farthest from ``goal``."""
    x, y, h = pose
    ends = []
    for head, k, length in arcs.arcs:
        phi = h + head
        if abs(k) < 1e-9:
            ex, ey = x + length * math.cos(phi), y + length * math.sin(phi)
        else:
            ex = x + (math.sin(phi + k * length) - math.sin(phi)) / k
            ey = y + (math.cos(phi) - math.cos(phi + k * length)) / k
        ends.append(math.hypot(ex - goal[0], ey - goal[1]))
    lo, hi = min(ends), max(ends)
    return [2 * (d - lo) / (hi - lo or 1.0) - 1 for d in ends]


def test_a_stolen_robot_steers_nobody_and_deceives_no_console(tmp_path: Path, tally: Tally) -> None:
    """Two-cars, secure, full topology. From t = 2 s the stolen R2 publishes, at every tick of
    the listener (~20 Hz): votes for R1's current goal favouring the arcs that end farthest
    from it; mission states led by R2 of term 5000+; an ``amendment_refused`` answer for
    requests 1-3 of the operator; an ``amended`` event whose data says ``node: R1``. The
    operator's console joins mid-mission linked to R1, R2 and the thief, and amends. Then: R1's
    node refused the votes, the console never showed R2 as leader and ended with the mission,
    the amendment was answered by R1 (the leader), and the record holds one amendment."""
    fleet = make_fleet(tmp_path / "fleet")
    sc = load_scenario("two-cars", fast=True)
    goals = {g.name: g.position for g in sc.goals}
    box: dict[str, Any] = {"leaders": set(), "answer": None}
    box["thief_ep"] = f"tls/127.0.0.1:{free_port()}"

    def amend(source: RemoteSource) -> None:
        try:
            box["answer"] = source.amend("(R1 | R2)(G9)", {"G9": (74.0, 6.0)})
        except Exception as exc:  # what it raised, for the assertion below
            box["answer"] = exc

    def attack(team: Team, rec: Recorder) -> None:
        st = rec.state
        t = rec.mission_time()
        if st is None or t is None or st.status != "running" or t < 2.0:
            return
        thief = box.get("thief")
        if thief is None:
            thief = box["thief"] = _Thief(
                fleet, team.mission, list(team.endpoints.values()), _arcs_of(sc, "R1"),
                listen=box["thief_ep"],
            )  # fmt: skip
        n = thief.sent.get("state", 0) + 1
        thief.put("state", MissionState("R2", t, term=5000 + n, revision=n, leader="R2",
                                        start=st.start, scale=st.scale, mission=st.mission,
                                        status="running"))  # fmt: skip
        goal, pose = st.assigned.get("R1"), rec.poses.get("R1")
        if thief.arcs is not None and goal in goals and pose is not None:
            votes = _votes_away(thief.arcs, (pose.x, pose.y, pose.heading), goals[goal])
            where = [pose.x, pose.y, pose.heading]
            thief.put("votes/R1", Votes("R2", t, robot="R1", goal=goal, pose=where, votes=votes))
        if thief.sent["state"] % 10 == 5:  # again and again: the first puts may precede links
            for k in (1, 2, 3):
                thief.put("events", NodeEvent("R2", t, event="amendment_refused", data={
                    "request": k, "operator": OPERATOR, "error": "forged by R2"}))  # fmt: skip
            thief.put("events", NodeEvent("R2", t, event="amended", data={
                "node": "R1", "mission": "(R1 | R2)(G1)", "operator": OPERATOR}))  # fmt: skip
        source = box.get("source")
        if source is None and t >= 6.0:
            # linked to R1, R2 and the stolen R2, as the operator's console may well be
            eps = (*team.endpoints.values(), box["thief_ep"])
            sec = secure_transport(fleet, OPERATOR, "operator", team.mission, ROBOTS)
            source = box["source"] = RemoteSource(
                sc, ZenohParams(team.mission, connect=eps, **sec), operator=OPERATOR
            )
            source.start()
        if source is not None:
            snap = source.snapshot()
            if snap.get("leader") is not None:
                box["leaders"].add(snap["leader"])
            if snap.get("status") == "running" and "amending" not in box:
                box["amending"] = threading.Thread(target=amend, args=(source,), daemon=True)
                box["amending"].start()

    params = TeamParams(
        str(resolve_scenario("two-cars")), time_scale=4.0, fast=True, secure=str(fleet)
    )
    try:
        result, codes, team = run_team(sc, params, timeout=150.0, on_tick=attack)
        source = box["source"]
        assert source is not None
        end = time.monotonic() + 10
        while not source.finished and time.monotonic() < end:
            time.sleep(0.05)
        assert "amending" in box
        box["amending"].join(15)
        final = source.snapshot()
        seen = dict(source.rec.refused)
        held = source.rec.held_events  # R2's, not recorded: dropped after a while
        console_events = list(source.rec.events)
    finally:  # the thief stays on until the console has seen the end
        if box.get("thief") is not None:
            box["thief"].close()
        if box.get("source") is not None:
            box["source"].stop()
    thief = box["thief"]
    s = result.summary.to_dict()
    logs = {r: team.log(r)[-1500:] for r in codes}
    assert thief.sent.get("votes/R1", 0) > 10 and thief.sent["state"] > 10, thief.sent
    # 1. the votes: refused by R1's node (they are the leader's word), R1 reached its goals
    r1 = s["distributed"]["nodes"]["R1"]
    assert r1["refused"].get("not-leader:votes", 0) > 0, (r1["refused"], logs)
    tally.record("stolen R2: votes steering R1", r1["refused"].get("not-leader:votes", 0) > 0)
    assert s["completed"] and "G9" in {g["goal"] for g in s["goals_reached"]}, (s, logs)
    # 2. the console joined mid-mission: never believed R2, ended with the mission
    assert box["leaders"] == {"R1"}, box["leaders"]
    assert final["finished"] and final["status"] == "complete" and final["leader"] == "R1", (
        {k: final.get(k) for k in ("finished", "status", "leader", "time")},
        s["completed"],
    )
    tally.record("stolen R2: a console joining mid-mission", box["leaders"] == {"R1"})
    # 3. the answer to the amendment is R1's, not the forged refusal
    assert isinstance(box["answer"], dict), box["answer"]
    tally.record("stolen R2: forged answers to the operator", isinstance(box["answer"], dict))
    # 4. events in R1's name: the record (and the console) hold one amendment, R1's
    assert [a["operator"] for a in s["amendments"]] == [OPERATOR], s["amendments"]
    amended = [e for e in result.events if e["event"] == "amended"]
    assert [e["node"] for e in amended] == ["R1"] and final["amendments"] == 1
    assert not any(e["node"] == "R2" and e["event"] == "amendment_refused" for e in result.events)
    tally.record("stolen R2: an event in R1's name", len(amended) == 1)
    # the console heard the forged events (it is linked to the thief) and refused them
    assert seen.get("event-field:node", 0) >= 1, seen
    assert seen.get("not-leader", 0) + held >= 1, (seen, held)
    assert [e["node"] for e in console_events if e["event"] == "amended"] == ["R1"]
    assert s["distributed"]["term"] < 5000


def test_on_the_ring_a_stolen_certificate_forges_no_other_members_message(
    tmp_path: Path, tally: Tally
) -> None:
    """Two-cars, secure ring (routers, whose access control must let any robot's certificate
    put under any robot's key): the stolen R2 puts under R1's keys a finished mission state
    of term 10**6 and R1's arrival at every goal, signed with its own key and unsigned. The
    nodes drop every one of them (``auth:*``) and the mission ends as a plain run does."""
    fleet = make_fleet(tmp_path / "fleet")
    sc = load_scenario("two-cars", fast=True)
    box: dict[str, Any] = {}

    def attack(team: Team, rec: Recorder) -> None:
        t = rec.mission_time()
        if t is None:
            return
        thief = box.get("thief")
        if thief is None:
            thief = box["thief"] = _Thief(fleet, team.mission, list(team.endpoints.values()))
        n = thief.sent.get("state", 0)
        done = MissionState("R1", t, term=10**6, revision=n, leader="R1", status="complete",
                            end_time=t)  # fmt: skip
        thief.put("state", done, as_key="R1", sign=n % 2 == 0)
        g = sc.goals[n % len(sc.goals)].name  # R1's arrival at each goal in turn
        thief.put("status", GoalArrival("R1", t, robot="R1", goal=g), as_key="R1")

    result, codes, team = _attacked(sc, fleet, attack, box, topology="ring", time_scale=10.0)
    s = result.summary.to_dict()
    logs = {r: team.log(r)[-1500:] for r in codes}
    assert box["thief"].sent["state"] > 10
    assert s["distributed"]["term"] < 10**6, (s["distributed"], logs)
    assert s["completed"], ({k: s[k] for k in ("goals_reached", "failed_robots")}, logs)
    want = sorted(g.name for g in sc.goals)
    assert sorted(g["goal"] for g in s["goals_reached"]) == want
    for robot, node in s["distributed"]["nodes"].items():
        auth = {k: v for k, v in node["dropped"].items() if k.startswith("auth:")}
        assert auth.get("auth:signature", 0) > 0 and auth.get("auth:unsigned", 0) > 0, (robot, auth)
    tally.record("ring: stolen R2 forging R1's state and arrivals", True)


def test_on_the_ring_a_stolen_certificate_keeps_no_dead_robot_alive(tmp_path: Path) -> None:
    """Two-cars, secure ring: the stolen R2 holds R2's liveliness token from the start (a
    router may hold any robot's token there) and records R2's signed poses; the real R2 is
    killed after four visits, and the thief replays those poses. R2's token stays up, but
    nothing new signed by R2 comes any more (a replay is no news): R2 counts as gone within the
    presence window, the leader fails it and R1 takes its goals over."""
    fleet = make_fleet(tmp_path / "fleet")
    sc = load_scenario("two-cars", fast=True)
    box: dict[str, Any] = {"poses": []}

    def capture(sample: zenoh.Sample) -> None:
        att = sample.attachment
        if len(box["poses"]) < 500 and att is not None:
            box["poses"].append((str(sample.key_expr), sample.payload.to_bytes(), att.to_bytes()))

    def attack(team: Team, rec: Recorder) -> None:
        if "thief" not in box:
            thief = box["thief"] = _Thief(fleet, team.mission, list(team.endpoints.values()))
            box["tokens"] = [
                s.liveliness().declare_token(f"grammps/{team.mission}/alive/R2")
                for s in thief.sessions
            ]
            box["sub"] = thief.sessions[0].declare_subscriber(
                f"grammps/{team.mission}/from/R2/pose", capture
            )
        if "killed" not in box and rec.state is not None and len(rec.state.visits) >= 4:
            box["killed"] = time.monotonic()
            team.signal("R2", 9)  # SIGKILL
        if "killed" in box and box["poses"]:
            key, body, att = box["poses"][box.setdefault("replayed", 0) % len(box["poses"])]
            box["replayed"] += 1
            for s in box["thief"].sessions:
                s.put(key, body, attachment=att)

    result, codes, team = _attacked(sc, fleet, attack, box, topology="ring", time_scale=10.0)
    s = result.summary.to_dict()
    logs = {r: team.log(r)[-1500:] for r in codes}
    assert "killed" in box and box.get("replayed", 0) > 20, box.get("replayed")
    shown = {k: s[k] for k in ("completed", "mission_time", "goals_reached", "failed_robots")}
    assert s["completed"] and s["failed_robots"] == ["R2"], (shown, logs)
    assert sorted(g["goal"] for g in s["goals_reached"]) == sorted(g.name for g in sc.goals)
    lost = [e for e in result.events if e["event"] == "robot_lost" and e["robot"] == "R2"]
    assert lost, [e["event"] for e in result.events]
