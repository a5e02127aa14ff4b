"""A minimal external robot for a grammps mission, written against Zenoh and msgpack alone.

It does not import grammps: it speaks the keys and messages of docs/distributed.md. It holds
its liveliness token, publishes its pose, follows the assignments the leader publishes for it,
drives straight to the goal it is sent to (this is where a real robot's own navigator goes),
reports each arrival until the mission state acknowledges it, and ends when the mission state
says the mission is over.

    python examples/robot_client.py --mission demo --robot R2 \\
        --connect tcp/127.0.0.1:7447 --start 5,5 --speed 1.5 \\
        --goal G1=20,5 --goal G2=20,15

In a secure fleet (``grammps node --secure DIR``) give it ``--secure DIR``, a fleet directory
holding ``ca.pem``, its own ``robots/<NAME>.pem`` and ``.key`` and the other robots'
certificates: its links are then TLS with its certificate, it signs every sample it puts (the
attachment: an ECDSA P-256 / SHA-256 signature with its key over ``b"grammps-sig-v1\\0" +
mission + b"\\0" + topic + b"\\0" + body``, see docs/security.md) and takes a mission state or
an assignment only with a valid signature of its sender. That needs the ``cryptography``
package too (imported only then).

Exit status: 0 the mission was completed, 1 it ended incomplete (or never started).
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time
from pathlib import Path

import msgpack
import zenoh


class Robot:
    """One external robot on a mission's keys."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.mission, self.name = args.mission, args.robot
        self.x, self.y = (float(v) for v in args.start.split(","))
        self.heading = 0.0
        self.speed = args.speed
        self.radius, self.length, self.width = args.radius, 2 * args.radius, 2 * args.radius
        self.tolerance = args.tolerance
        self.goals = {}
        for g in args.goal:
            name, _, xy = g.partition("=")
            gx, gy = (float(v) for v in xy.split(","))
            self.goals[name] = (gx, gy)
        self.run = time.time_ns()  # this incarnation: a larger run restarts the numbering
        self.seq: dict[str, int] = {}
        self.lock = threading.Lock()
        self.state: dict | None = None  # the latest mission state (highest term, revision)
        self.goal: str | None = None
        self.arrivals: list[tuple[str, float]] = []  # (goal, time) not yet acknowledged
        cfg = zenoh.Config()
        cfg.insert_json5("mode", '"peer"')
        cfg.insert_json5("scouting/multicast/enabled", "false")
        cfg.insert_json5("scouting/gossip/enabled", "false")
        cfg.insert_json5("listen/endpoints", json.dumps(args.listen))
        cfg.insert_json5("connect/endpoints", json.dumps(args.connect))
        self.signer = None
        if args.secure:
            self.signer = Signer(Path(args.secure), self.name, self.mission)
            cfg.insert_json5("transport/link/tls", json.dumps(self.signer.tls))
        self.session = zenoh.open(cfg)
        root = f"grammps/{self.mission}"
        self.root = root
        self.token = self.session.liveliness().declare_token(f"{root}/alive/{self.name}")
        # every key names its sender: grammps/<mission>/from/<sender>/<topic>
        self.subs = [
            self.session.declare_subscriber(f"{root}/from/*/state", self.on_state),
            self.session.declare_subscriber(f"{root}/from/*/assign", self.on_assign),
        ]

    # -- receiving: decode, check what we use, ignore the rest ---------------------------

    def decode(self, sample: zenoh.Sample, topic: str) -> dict | None:
        if self.signer is not None and not self.signer.check(sample, topic):
            return None  # not signed by the member its key names
        try:
            body = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        except (ValueError, msgpack.UnpackException):
            return None
        return body if isinstance(body, dict) and body.get("v") == 1 else None

    def on_state(self, sample: zenoh.Sample) -> None:
        m = self.decode(sample, "state")
        if m is None or m.get("type") != "mission_state":
            return
        with self.lock:
            old = self.state
            if old is None or (m["term"], m["revision"]) > (old["term"], old["revision"]):
                self.state = m
                acked = {(a[0], a[1], round(a[2], 6)) for a in m["acked"]}
                self.arrivals = [
                    (g, t) for g, t in self.arrivals if (self.name, g, round(t, 6)) not in acked
                ]

    def on_assign(self, sample: zenoh.Sample) -> None:
        m = self.decode(sample, "assign")
        if m is None or m.get("type") != "assignment" or m.get("robot") != self.name:
            return
        with self.lock:
            if self.state is not None and m.get("sender") != self.state["leader"]:
                return  # only the leader's word counts
            goal = m.get("goal")
            self.goal = goal if goal in self.goals else None

    # -- sending: the envelope, then the message's fields ---------------------------------

    def send(self, topic: str, kind: str, t: float, **fields: object) -> None:
        seq = self.seq.get(topic, 0) + 1
        self.seq[topic] = seq
        body = {"v": 1, "type": kind, "sender": self.name, "seq": seq, "time": max(0.0, t)}
        body.update(run=self.run, stamp=time.time(), **fields)
        payload = msgpack.packb(body)
        sig = self.signer.sign(topic, payload) if self.signer is not None else None
        self.session.put(f"{self.root}/from/{self.name}/{topic}", payload, attachment=sig)

    def mission_time(self) -> float | None:
        s = self.state
        if s is None or s["status"] == "starting":
            return None
        return max(0.0, (time.time() - s["start"]) * s["scale"])

    # -- the loop --------------------------------------------------------------------------

    def run_mission(self, period: float = 0.1) -> int:
        self.send("arcs", "arc_set", 0.0, arcs=[])  # no arcs: it takes no votes
        last_repeat = 0.0
        last = time.time()
        while True:
            time.sleep(period)
            now = time.time()
            with self.lock:
                state, goal = self.state, self.goal
                t = self.mission_time()
            if state is not None and state["status"] in ("complete", "incomplete"):
                return 0 if state["status"] == "complete" else 1
            if t is None:
                continue
            moving = False
            if goal is not None:
                gx, gy = self.goals[goal]
                d = math.hypot(gx - self.x, gy - self.y)
                if d <= self.tolerance:
                    with self.lock:
                        if not any(g == goal for g, _ in self.arrivals):
                            self.arrivals.append((goal, t))
                        self.goal = None  # arrived: wait for the next assignment
                else:
                    step = min(d, self.speed * state["scale"] * (now - last))
                    self.heading = math.atan2(gy - self.y, gx - self.x)
                    self.x += step * math.cos(self.heading)
                    self.y += step * math.sin(self.heading)
                    moving = True
            last = now
            self.send(
                "pose",
                "pose",
                t,
                x=self.x,
                y=self.y,
                heading=self.heading,
                speed=self.speed if moving else 0.0,
                moving=moving,
                priority=100,
                radius=self.radius,
                length=self.length,
                width=self.width,
            )
            if now - last_repeat >= 0.3:  # repeat arrivals until the mission state has them
                last_repeat = now
                with self.lock:
                    pending = list(self.arrivals)
                for g, ta in pending:
                    self.send("status", "goal_arrival", ta, robot=self.name, goal=g)

    def close(self) -> None:
        self.token.undeclare()
        self.session.close()


class Signer:
    """A secure fleet's side: TLS files, signing with this robot's key, checking the others'."""

    def __init__(self, fleet: Path, name: str, mission: str) -> None:
        from cryptography import x509
        from cryptography.hazmat.primitives import hashes, serialization
        from cryptography.hazmat.primitives.asymmetric import ec

        self.mission = mission
        self.algorithm = ec.ECDSA(hashes.SHA256())
        cert, key = fleet / "robots" / f"{name}.pem", fleet / "robots" / f"{name}.key"
        self.tls = {
            "root_ca_certificate": str(fleet / "ca.pem"),
            "listen_private_key": str(key),
            "listen_certificate": str(cert),
            "connect_private_key": str(key),
            "connect_certificate": str(cert),
            "enable_mtls": True,
            "verify_name_on_connect": False,
        }
        self.key = serialization.load_pem_private_key(key.read_bytes(), password=None)
        # the robots' public keys (their certificates the fleet's authority signed: its links
        # checked them; a file here that is not the authority's is not read)
        ca = x509.load_pem_x509_certificate((fleet / "ca.pem").read_bytes())
        self.public = {}
        for pem in sorted((fleet / "robots").glob("*.pem")):
            c = x509.load_pem_x509_certificate(pem.read_bytes())
            c.verify_directly_issued_by(ca)
            self.public[pem.stem] = c.public_key()

    def data(self, topic: str, payload: bytes) -> bytes:
        return (
            b"grammps-sig-v1\0" + self.mission.encode() + b"\0" + topic.encode() + b"\0" + payload
        )

    def sign(self, topic: str, payload: bytes) -> bytes:
        return self.key.sign(self.data(topic, payload), self.algorithm)

    def check(self, sample: zenoh.Sample, topic: str) -> bool:
        sender = str(sample.key_expr).split("/")[3]  # grammps/<mission>/from/<sender>/...
        att, pk = sample.attachment, self.public.get(sender)
        if att is None or pk is None:
            return False
        try:
            pk.verify(att.to_bytes(), self.data(topic, sample.payload.to_bytes()), self.algorithm)
        except Exception:  # InvalidSignature, or a malformed one
            return False
        return True


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--mission", required=True)
    p.add_argument("--robot", required=True)
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--start", required=True, help="x,y")
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--radius", type=float, default=0.5)
    p.add_argument("--tolerance", type=float, default=1.0)
    p.add_argument("--goal", action="append", default=[], help="NAME=x,y")
    p.add_argument("--secure", default="", help="a fleet directory: TLS links, signed samples")
    robot = Robot(p.parse_args())
    try:
        return robot.run_mission()
    finally:
        robot.close()


if __name__ == "__main__":
    raise SystemExit(main())
