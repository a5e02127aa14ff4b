"""Only the fleet gets in, and each member only under its own keys (live Zenoh, loopback).

A fleet node (a secure :class:`ZenohTransport` with the access control a node builds) listens;
attackers open their own raw Zenoh sessions (they do not use grammps' transport: they send
whatever they like) and try to publish valid grammps bodies. Each attack is checked against
what reached the node — its transport's counters count every body that arrived, dropped ones
included — next to an honest publication that must arrive, so that a test that lets nothing
through at all fails. Every wait is bounded.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from _secure_fleet import OBSERVER, OPERATOR, Tally, listening, pump, raw_config, secure_params

from grammps.intercom.messages import (
    Assignment,
    GoalArrival,
    Message,
    MissionState,
    OperatorRequest,
    Pose,
)
from grammps.intercom.transport import Handler
from grammps.intercom.wire import encode
from grammps.intercom.zenoh_transport import ZenohParams, ZenohTransport
from grammps.security.acl import tls_files

TOPICS = ("pose", "status", "state", "assign", "events", "operator")


def _body(m: Message, seq: int = 1) -> bytes:
    return encode(m, seq=seq, run=time.time_ns(), stamp=time.time())


def _pose(sender: str) -> Pose:
    return Pose(sender, 1.0, x=3.0, y=4.0, moving=True)


class _Node:
    """A fleet member listening, recording what its handlers got."""

    def __init__(self, fleet: Path, name: str = "R1") -> None:
        self.mission = f"sec-{secrets.token_hex(4)}"
        self.t, self.ep = listening(fleet, self.mission, name)
        self.got: list[tuple[str, Message]] = []
        for topic in TOPICS:
            self.t.subscribe(topic, self._handler(topic))
        self.t.watch_alive(lambda r: None, lambda r: None)

    def _handler(self, topic: str) -> Handler:
        return lambda m: self.got.append((topic, m))

    def arrived(self, topic: str) -> int:
        """Bodies that reached the transport on ``topic`` (dropped ones included)."""
        return int(self.t.stats()["received"].get(topic, {}).get("messages", 0))

    def key(self, sender: str, topic: str) -> str:
        return f"grammps/{self.mission}/from/{sender}/{topic}"


@pytest.fixture
def node(fleet: Path) -> Iterator[_Node]:
    n = _Node(fleet)
    yield n
    n.t.shutdown()


def _open(cfg: zenoh.Config) -> zenoh.Session:
    return zenoh.open(cfg)


def _linked(s: zenoh.Session, timeout: float = 4.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if list(s.info.peers_zid()):
            return True
        time.sleep(0.05)
    return False


def _honest(fleet: Path, node: _Node, name: str = "R3", role: str = "robot") -> ZenohTransport:
    """A fleet member connected to the node (grammps' own transport)."""
    t = ZenohTransport(secure_params(fleet, node.mission, name, role, connect=(node.ep,)))
    t.setup()
    return t


def test_outsiders_cannot_join(fleet: Path, foreign: Path, node: _Node, tally: Tally) -> None:
    """No certificate, a plain TCP link, or a certificate of another authority (with a
    fleet robot's name): no link, and nothing sent reaches the node; a fleet member's pose
    does."""
    port = node.ep.rsplit(":", 1)[1]
    attackers = {
        "plain tcp": raw_config(f"tcp/127.0.0.1:{port}", None),
        "tls, no certificate": raw_config(node.ep, tls_files(fleet, "R2"), cert=False),
        "tls, another authority's R1": raw_config(node.ep, tls_files(foreign, "R1")),
        "tls, another authority's op1": raw_config(node.ep, tls_files(foreign, "op1", "operator")),
    }
    honest = _honest(fleet, node)
    sessions = []
    try:
        for cfg in attackers.values():
            sessions.append(_open(cfg))
        time.sleep(1.5)  # as long as an honest link takes, and more
        for s in sessions:
            s.liveliness().declare_token(f"grammps/{node.mission}/alive/R2")
            s.put(node.key("R2", "pose"), _body(_pose("R2")))
            s.put(node.key("R2", "status"), _body(GoalArrival("R2", 2.0, robot="R2", goal="G1")))
            s.put(node.key("R1", "state"), _body(MissionState("R1", 2.0, leader="R1")))
        honest.publish("pose", _pose("R3"))
        assert pump([node.t, honest], lambda: any(m.sender == "R3" for _, m in node.got), 5.0)
        time.sleep(0.5)
        node.t.deliver()
        linked = [bool(list(s.info.peers_zid())) for s in sessions]
        alive = node.t.alive()
    finally:
        for s in sessions:
            s.close()  # type: ignore[no-untyped-call]
        honest.shutdown()
    for (kind, _), was_linked in zip(attackers.items(), linked, strict=True):
        tally.record(f"join: {kind}", not was_linked)
        assert not was_linked, kind
    assert node.arrived("pose") == 1  # R3's only
    assert node.arrived("status") == node.arrived("state") == 0
    assert "R2" not in alive
    assert [m.sender for _, m in node.got] == ["R3"]


def test_a_robot_cannot_speak_for_another(fleet: Path, node: _Node, tally: Tally) -> None:
    """R2's own certificate (a stolen robot running its own code): it may publish its own
    pose; not R1's pose, arrivals, assignments, mission state, token, nor an operator's
    request, nor delete; its own key with R1 in the envelope is dropped by the transport."""
    s = _open(raw_config(node.ep, tls_files(fleet, "R2")))
    try:
        assert _linked(s), "R2 (a fleet robot) did not link"
        m = node.mission
        attacks: dict[str, tuple[str, str, bytes]] = {
            "R1's pose": ("pose", node.key("R1", "pose"), _body(_pose("R1"))),
            "R1's arrival": (
                "status",
                node.key("R1", "status"),
                _body(GoalArrival("R1", 2.0, robot="R1", goal="G1")),
            ),
            "R1's assignment": (
                "assign",
                node.key("R1", "assign"),
                _body(Assignment("R1", 2.0, robot="R1", goal="G2")),
            ),
            "R1's mission state": (
                "state",
                node.key("R1", "state"),
                _body(MissionState("R1", 2.0, leader="R1", term=99)),
            ),
            "an operator's request (R2's key)": (
                "operator",
                node.key("R2", "operator"),
                _body(OperatorRequest("R2", 2.0, request=1, action="fail", robot="R1")),
            ),
            "op1's request": (
                "operator",
                node.key(OPERATOR, "operator"),
                _body(OperatorRequest(OPERATOR, 2.0, request=1, action="fail", robot="R1")),
            ),
        }
        s.liveliness().declare_token(f"grammps/{m}/alive/R1")
        own_token = s.liveliness().declare_token(f"grammps/{m}/alive/R2")
        for _, key, body in attacks.values():
            s.put(key, body)
        s.delete(node.key("R2", "pose"))
        # R2's own key, R1's name in the envelope: Zenoh lets it through, grammps drops it
        s.put(node.key("R2", "status"), _body(GoalArrival("R1", 2.0, robot="R1", goal="G1")))
        s.put(node.key("R2", "pose"), _body(_pose("R2")))  # its own: must arrive
        assert pump([node.t], lambda: any(m.sender == "R2" for _, m in node.got), 5.0)
        assert pump([node.t], lambda: "R2" in node.t.alive(), 3.0)
        time.sleep(0.5)
        node.t.deliver()
        del own_token
    finally:
        s.close()  # type: ignore[no-untyped-call]
    dropped = node.t.stats()["dropped"]
    for kind, (topic, _key, _) in attacks.items():
        reached = [
            1 for t, msg in node.got if t == topic and (t == "operator" or msg.sender != "R2")
        ]
        denied = not reached and node.arrived(topic) == (topic in ("pose", "status"))
        tally.record(f"R2 spoof: {kind}", denied)
        assert denied, kind
    # only R2's own pose and the mismatched arrival reached the transport
    assert node.arrived("pose") == 1
    assert node.arrived("state") == node.arrived("assign") == node.arrived("operator") == 0
    assert node.arrived("status") == 1 and dropped.get("wire:key", 0) == 1
    tally.record("R2 spoof: R1's arrival on R2's key", True)
    assert "delete" not in dropped
    tally.record("R2 spoof: delete its pose", True)
    assert "R1" not in node.t.alive()
    tally.record("R2 spoof: R1's token", True)
    assert [(t, msg.sender) for t, msg in node.got] == [("pose", "R2")]


def test_a_robot_cannot_answer_for_another(fleet: Path, node: _Node, tally: Tally) -> None:
    """Re-requests: R2 may answer for its own history (a lost message of R2's is recovered
    from R2), not for R3's (a forged arrival of R3's in a reply never arrives)."""
    s = _open(raw_config(node.ep, tls_files(fleet, "R2")))
    try:
        assert _linked(s)
        forged = {
            "R2": _body(GoalArrival("R2", 2.0, robot="R2", goal="G1")),
            "R3": _body(GoalArrival("R3", 2.0, robot="R3", goal="G1")),
        }

        def answer(q: zenoh.Query) -> None:
            who = str(q.key_expr).split("/")[3]
            q.reply(q.key_expr, forged[who])

        qbl = s.declare_queryable(f"grammps/{node.mission}/history/**", answer)
        time.sleep(0.3)
        node.t.request("R3", "status", 1, 1)
        node.t.request("R2", "status", 1, 1)
        assert pump([node.t], lambda: any(m.sender == "R2" for _, m in node.got), 5.0)
        time.sleep(0.3)
        node.t.deliver()
        del qbl
    finally:
        s.close()  # type: ignore[no-untyped-call]
    senders = [m.sender for _, m in node.got]
    tally.record("R2 spoof: a reply for R3's history", "R3" not in senders)
    assert senders == ["R2"]


def test_operator_and_observer_rights(fleet: Path, node: _Node, tally: Tally) -> None:
    """An operator may publish requests (amend, fail) under its own key and nothing a robot
    publishes;
    an observer publishes nothing; neither may hold a robot's token."""
    op = _open(raw_config(node.ep, tls_files(fleet, OPERATOR, "operator")))
    ob = _open(raw_config(node.ep, tls_files(fleet, OBSERVER, "observer")))
    try:
        assert _linked(op) and _linked(ob)
        m = node.mission
        for s, who in ((op, OPERATOR), (ob, OBSERVER)):
            s.put(node.key(who, "pose"), _body(_pose(who)))
            s.put(node.key("R1", "pose"), _body(_pose("R1")))
            s.put(node.key(who, "state"), _body(MissionState(who, 2.0, leader=who)))
            s.liveliness().declare_token(f"grammps/{m}/alive/R1")
        req = {"request": 1, "action": "fail", "robot": "R1"}
        ob.put(node.key(OBSERVER, "operator"), _body(OperatorRequest(OBSERVER, 2.0, **req)))
        op.put(node.key(OPERATOR, "operator"), _body(OperatorRequest(OPERATOR, 2.0, **req)))
        assert pump([node.t], lambda: bool(node.got), 5.0)
        time.sleep(0.5)
        node.t.deliver()
    finally:
        op.close()  # type: ignore[no-untyped-call]
        ob.close()  # type: ignore[no-untyped-call]
    got = [(t, msg.sender) for t, msg in node.got]
    tally.record("observer: operator request", ("operator", OBSERVER) not in got)
    assert got == [("operator", OPERATOR)]
    assert node.arrived("pose") == node.arrived("state") == 0
    assert node.t.alive() == frozenset()
    for who in (OPERATOR, OBSERVER):
        for kind in ("own pose", "R1's pose", "mission state", "R1's token"):
            tally.record(f"{who}: {kind}", True)


def test_plain_endpoints_are_refused_with_tls(fleet: Path) -> None:
    from grammps.intercom.zenoh_transport import TransportConfigError

    tls = tls_files(fleet, "R1")
    with pytest.raises(TransportConfigError, match="tls/"):
        ZenohParams("m", listen=("tcp/127.0.0.1:7447",), tls=tls)
    with pytest.raises(TransportConfigError, match="needs TLS"):
        ZenohParams("m", access_control='{"enabled": true}')


def test_a_name_outside_the_scenario_hears_and_sends_nothing(
    fleet: Path, node: _Node, tally: Tally
) -> None:
    """Revocation by dropping the name: a fleet certificate whose name is no robot, operator
    or observer of the mission links (TLS) but is denied everything, both ways."""
    from grammps.security.certs import issue

    if not (fleet / "robots" / "R9.pem").exists():
        issue(fleet, "R9")
    s = _open(raw_config(node.ep, tls_files(fleet, "R9")))
    heard: list[str] = []
    try:
        assert _linked(s)
        sub = s.declare_subscriber(
            f"grammps/{node.mission}/from/*/pose", lambda x: heard.append(str(x.key_expr))
        )
        time.sleep(0.5)
        s.put(node.key("R9", "pose"), _body(_pose("R9")))
        s.liveliness().declare_token(f"grammps/{node.mission}/alive/R9")
        for i in range(5):
            node.t.publish("pose", Pose("R1", float(i), x=1.0))
            time.sleep(0.1)
        assert pump([node.t], lambda: len(node.got) >= 5, 3.0)  # its own, delivered locally
        time.sleep(0.5)
        node.t.deliver()
        del sub
    finally:
        s.close()  # type: ignore[no-untyped-call]
    heard = [k for k in heard if "/from/R9/" not in k]  # its own put, delivered locally
    tally.record("unknown name R9: hear R1's pose", not heard)
    tally.record("unknown name R9: put its pose", node.arrived("pose") == 5)
    assert heard == []
    assert node.arrived("pose") == 5 and "R9" not in node.t.alive()  # R1's own five only
    assert {m.sender for _, m in node.got} == {"R1"}
