"""End-to-end signatures: every sample is signed by its sender and checked before anything else,
so that a router or a stolen certificate cannot speak in another member's name on any
topology; a replayed body is dropped before any statistic (real Zenoh sessions on loopback)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import zenoh
from _secure_fleet import OPERATOR, ROBOTS, Tally, free_port, make_fleet, pump, raw_config
from cryptography.hazmat.primitives.asymmetric import ec

from grammps.intercom.auth import signed_bytes
from grammps.intercom.messages import GoalArrival, Message, MissionState, RobotStatus
from grammps.intercom.wire import encode
from grammps.intercom.zenoh_transport import TransportError, ZenohParams, ZenohTransport
from grammps.security.acl import secure_transport, tls_files
from grammps.security.certs import CertError, init_authority, issue
from grammps.security.signing import FleetAuthenticity, fleet_authenticity

MISSION = "sig"


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_fleet(tmp_path_factory.mktemp("sig") / "fleet")


def _ring_pair(fleet: Path) -> tuple[ZenohTransport, ZenohTransport, str]:
    """R1 and R2 as routers (the ring's access control: any robot may put under any robot's
    key, as a router forwarding for the others must), R2 listening, R1 connected to it."""
    for _ in range(10):
        ep = f"tls/127.0.0.1:{free_port()}"
        r2 = ZenohTransport(_router(fleet, "R2", listen=(ep,)))
        try:
            r2.setup()
        except TransportError:
            continue
        r1 = ZenohTransport(_router(fleet, "R1", connect=(ep,)))
        r1.setup()
        return r1, r2, ep
    raise RuntimeError("no free port")


def _router(fleet: Path, name: str, **kw: object) -> ZenohParams:
    sec = secure_transport(fleet, name, "robot", MISSION, list(ROBOTS), forwarding=True)
    return ZenohParams(MISSION, mode="router", **sec, **kw)  # type: ignore[arg-type]


def _collect(t: ZenohTransport, topic: str) -> list[Message]:
    got: list[Message] = []
    t.subscribe(topic, got.append)
    return got


def test_a_router_cannot_speak_for_another_member(fleet: Path, tally: Tally) -> None:
    """A session holding R2's certificate (a stolen one, or a router on the ring) puts under
    R1's keys, which the ring's access control lets through: unsigned, signed with R2's key,
    and R1's own signed body altered by a byte. Each is dropped before it is unpacked, counted
    by reason; R1's honest messages, signed, get through."""
    r1, r2, ep = _ring_pair(fleet)
    got = _collect(r2, "status")
    thief = zenoh.open(raw_config(ep, tls_files(fleet, "R2")))
    stolen = fleet_authenticity(fleet, "R2", "robot", ROBOTS)
    try:
        assert pump([r1, r2], lambda: bool(r2.peers()), 10)
        key = f"grammps/{MISSION}/from/R1/status"
        body = encode(GoalArrival("R1", 1.0, robot="R1", goal="G1"), seq=1, run=1)
        forged = {
            "unsigned": (body, None),
            "signer": (body, stolen.sign(signed_bytes(MISSION, "status", body))),
        }
        # R1's own signature over another body: bound to the bytes it signed
        honest = encode(GoalArrival("R1", 1.0, robot="R1", goal="G2"), seq=1, run=2)
        r1_auth = fleet_authenticity(fleet, "R1", "robot", ROBOTS)
        sig = r1_auth.sign(signed_bytes(MISSION, "status", honest))
        forgeries = [
            *forged.values(),
            (honest.replace(b"G2", b"G3"), sig),
            # and a body signed for another topic, moved to status
            (honest, r1_auth.sign(signed_bytes(MISSION, "pose", honest))),
        ]

        def dropped() -> dict[str, int]:
            return r2.stats()["dropped"]

        # sent again until R2 has counted them (the thief's first puts may precede its link)
        for _ in range(50):
            for b, att in forgeries:
                thief.put(key, b, attachment=att)
            if pump([r1, r2], lambda: dropped().get("auth:unsigned", 0) > 0, 0.2):
                break
        r1.publish("status", RobotStatus("R1", 2.0, robot="R1", state="ok"))

        def through() -> bool:
            d = dropped()
            return d.get("auth:signature", 0) >= 3 and any(isinstance(m, RobotStatus) for m in got)

        assert pump([r1, r2], through, 10), dropped()
        d = dropped()
        assert d.get("auth:unsigned", 0) >= 1 and d.get("auth:signer") is None
        # R2's key over R1's key: the signature is checked against R1's certificate; each
        # round of forgeries counts one unsigned and three bad signatures
        assert d["auth:signature"] >= 3 * d["auth:unsigned"] - 3, d
        assert [type(m).__name__ for m in got] == ["RobotStatus"], got
        tally.record("ring: unsigned / R2-signed / altered / moved bodies under R1's key", True)
    finally:
        thief.close()  # type: ignore[no-untyped-call]
        r1.shutdown()
        r2.shutdown()


def test_a_reply_to_a_re_request_is_checked_as_its_sender_signed_it(fleet: Path) -> None:
    """A lost reliable message is recovered through a re-request; the reply is signed by its
    sender and checked like a publication (and a third node may answer with the sender's own
    signature, on the ring)."""
    r1, r2, _ = _ring_pair(fleet)
    got = _collect(r2, "status")
    try:
        assert pump([r1, r2], lambda: bool(r2.peers()), 10)
        # until R2's subscription has reached R1 (before, R1 drops what it sends)
        for i in range(50):
            r1.publish("status", RobotStatus("R1", float(i), robot="R1", state="ok"))
            if pump([r1, r2], lambda: bool(got), 0.2):
                break
        for i in range(2):
            r1.publish("status", RobotStatus("R1", 100.0 + i, robot="R1", state="ok"))
        assert pump([r1, r2], lambda: any(m.time == 101.0 for m in got), 10)
        got.clear()

        def answered() -> bool:
            return r2.stats()["dropped"].get("duplicate", 0) >= 3

        # the replies are duplicates here (already delivered), so they are counted, verified;
        # asked again while none came (a reply may miss its 2 s on a loaded machine)
        for _ in range(5):
            r2.request("R1", "status", 1, 3, run=r1.run)
            if pump([r1, r2], answered, 5):
                break
        assert answered(), r2.stats()["dropped"]
        assert not any(k.startswith("auth:") for k in r2.stats()["dropped"])
    finally:
        r1.shutdown()
        r2.shutdown()


def test_a_replay_is_counted_as_dropped_never_as_a_latency_sample() -> None:
    """Replayed copies of a status message (and of old poses) are dropped as duplicates
    (stale) before any statistic: the latency samples count the original only."""
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    rx = ZenohTransport(ZenohParams(MISSION, listen=(ep,)))
    rx.setup()
    got: list[Message] = []
    rx.subscribe("status", got.append)
    rx.subscribe("pose", got.append)
    cfg = raw_config(ep, None)
    s = zenoh.open(cfg)
    try:
        assert pump([rx], lambda: bool(rx.peers()), 10)
        body = encode(
            RobotStatus("R1", 1.0, robot="R1", state="ok"), seq=1, run=5, stamp=time.time() - 30
        )
        for _ in range(20):  # the original, then 19 replays with the old stamp
            s.put(f"grammps/{MISSION}/from/R1/status", body)
        assert pump([rx], lambda: rx.stats()["dropped"].get("duplicate", 0) == 19, 10)
        st = rx.stats()
        assert st["latency"]["status"]["count"] == 1
        assert st["latency_all"]["count"] == 1
        assert len(got) == 1
    finally:
        s.close()  # type: ignore[no-untyped-call]
        rx.shutdown()


def test_signing_needs_every_robots_certificate_and_the_members_own_key(tmp_path: Path) -> None:
    d = tmp_path / "fleet"
    init_authority(d)
    issue(d, "R1")
    with pytest.raises(CertError, match=r"no robots/R2\.pem: every robot's certificate"):
        fleet_authenticity(d, "R1", "robot", ["R1", "R2"])
    issue(d, "R2")
    issue(d, OPERATOR, "operator")
    auth = fleet_authenticity(d, "R1", "robot", ["R1", "R2"])
    assert auth.name == "R1" and auth.members == {"R1", "R2", OPERATOR}
    observer = fleet_authenticity(d, "R1", "observer", ["R1", "R2"])
    assert observer.name == ""
    with pytest.raises(ValueError, match="no signing key"):
        observer.sign(b"x")
    # R1's key swapped for another: refused at start
    other = ec.generate_private_key(ec.SECP256R1())
    from cryptography.hazmat.primitives import serialization

    (d / "robots" / "R1.key").write_bytes(
        other.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )
    )
    with pytest.raises(CertError, match=r"not the key of R1\.pem"):
        fleet_authenticity(d, "R1", "robot", ["R1", "R2"])


def test_a_session_signs_only_as_its_member() -> None:
    """A message under another sender is not sent (``send:auth``): a node cannot sign for
    another robot."""
    k = ec.generate_private_key(ec.SECP256R1())
    auth = FleetAuthenticity("R1", k, {"R1": k.public_key()})
    t = ZenohTransport(ZenohParams(MISSION, listen=(f"tcp/127.0.0.1:{free_port()}",), auth=auth))
    t.setup()
    try:
        t.publish("state", MissionState("R2", 1.0, leader="R2"))
        t.publish("state", MissionState("R1", 1.0, leader="R1"))
        st = t.stats()
        assert st["dropped"] == {"send:auth": 1} and st["sent"]["state"]["messages"] == 1
    finally:
        t.shutdown()
