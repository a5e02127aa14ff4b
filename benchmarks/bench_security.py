"""Benchmark: what TLS with mutual authentication, access control and signed samples cost.

* ``sign``: the cost per message of the end-to-end signatures (ECDSA P-256 over SHA-256 with
  the member's certificate key, :class:`~grammps.security.signing.FleetAuthenticity`) on real
  bodies (:func:`grammps.intercom.wire.encode` of a ``Pose``, a ``MapUpdate`` of 50 cells, a
  ``MissionState`` of a five-robot, 18-goal mission halfway through, an ``Assignment``): each
  sign and each check of ``signed_bytes(mission, topic, body)`` (what the transport does per
  sample) timed on its own, p50 and p99 over ``--signs`` iterations. The peer, timed in the
  same loop: :func:`~grammps.intercom.wire.decode` of the same body (what every message costs
  already), and the ratio verify / decode.
* ``ping``: half round trips of a pose between two transports on loopback (R1 publishes a
  pose, R2's handler answers with its own, in a thread calling ``deliver()``): plain
  (``tcp/127.0.0.1``), TLS only (``tls/127.0.0.1``, mutual authentication, the access control
  of a three-robot mission, no signatures) and TLS + signatures (what a secure node runs,
  :func:`grammps.security.acl.secure_transport`: every sample signed and checked): p50 and
  p99, and the cost of TLS and of the signatures alone.
* ``team``: the same five-robot team (``five-omni --fast``, five ``grammps node`` processes,
  full topology, time scale 4, lease 1,000 ms, as ``bench_distributed.py``) run plain and
  ``--secure`` (TLS + access control + signed samples) in turn
  (``grammps.node.launch.run_team``); per run, the message latency (sender's stamp to
  arrival) each node reports: the p99 over every message it received in the run at the worst
  node and at the median node, the worst topic's p99 at the worst node (a topic of a few
  hundred samples: assignments come in bursts), the pose p99 at the worst node, the median
  p50; the ``auth:*`` drops summed over the nodes (0 in an honest run) and the goals reached
  (every run must reach all 18).

Run: ``python benchmarks/bench_security.py [--runs sign,ping,team] [--repeats 2]
[--pings 2000] [--signs 2000]``. The goal: security (TLS and signatures) adds at most 1 ms to
the p99.
"""

from __future__ import annotations

import argparse
import random
import socket
import statistics
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from grammps.cli.node_cmd import load_scenario
from grammps.intercom.auth import AUTH_DROPS, signed_bytes
from grammps.intercom.messages import Assignment, MapUpdate, Message, MissionState, Pose
from grammps.intercom.wire import decode, encode
from grammps.intercom.zenoh_transport import ZenohParams, ZenohTransport
from grammps.node.launch import TeamParams, run_team
from grammps.security.acl import access_control_json, secure_transport, tls_files
from grammps.security.certs import init_authority, issue
from grammps.security.signing import fleet_authenticity
from grammps.sim.scenario import resolve_scenario

SCENARIO = "five-omni"
#: the bench's own fleet: the robots of the ``sign`` and ``ping`` runs
FLEET = ["R1", "R2", "R3"]
#: the security of a ``ping`` transport: none, TLS and access control, TLS and signatures
PING_KINDS = ("plain", "TLS only", "TLS + sig")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def _messages() -> dict[str, tuple[str, Message]]:
    """Typical messages by name: (their topic, the message)."""
    sc = load_scenario(SCENARIO, fast=True)
    robots, goals = list(sc.robot_names), list(sc.goal_names)
    rng = random.Random(0)
    cells = [[rng.randrange(1000), rng.randrange(1000)] for _ in range(50)]
    done = goals[:9]  # halfway through the mission
    left = goals[9:]
    plan = {r: left[i :: len(robots)] for i, r in enumerate(robots)}
    visits = [[robots[i % len(robots)], g, 10.0 + 7.5 * i] for i, g in enumerate(done)]
    state = MissionState(
        "R1",
        80.0,
        term=1,
        revision=42,
        leader="R1",
        start=time.time() - 20.0,
        scale=4.0,
        mission=sc.mission,
        visits=visits,
        plan=plan,
        assigned={r: (p[0] if p else None) for r, p in plan.items()},
        holding={"R3": done[-1]},
        acked=visits,
        leaders=[["R1", 0.0]],
        status="running",
        replans=3,
        cost=412.5,
    )
    pose = Pose("R1", 12.5, x=31.25, y=-7.5, heading=1.2, speed=0.8, moving=True,
                priority=2, radius=0.6, length=1.1, width=0.7)  # fmt: skip
    return {
        "pose": ("pose", pose),
        "map_update (50 cells)": (
            "map",
            MapUpdate("R1", 12.5, cells=cells, obstacle=[rng.random() < 0.3 for _ in cells]),
        ),
        f"mission_state ({len(robots)} r, {len(goals)} g)": ("state", state),
        "assignment": (
            "assign",
            Assignment("R1", 80.0, robot="R2", goal=plan["R2"][0], route=plan["R2"]),
        ),
    }


def sign(fleet: Path, n: int) -> list[list[str]]:
    """Per message type: body bytes, sign / verify / decode p50 and p99 (µs), verify / decode."""
    signer = fleet_authenticity(fleet, "R1", "robot", FLEET)
    checker = fleet_authenticity(fleet, "R2", "robot", FLEET)
    rows = []
    for name, (topic, m) in _messages().items():
        body = encode(m, seq=7, run=1, stamp=time.time())
        assert decode(body).message == m
        ts: dict[str, list[float]] = {"sign": [], "verify": [], "decode": []}
        size = 0
        for _ in range(n):  # interleaved: the three see the same noise
            t0 = time.perf_counter_ns()
            sig = signer.sign(signed_bytes("bench", topic, body))
            t1 = time.perf_counter_ns()
            why = checker.check("R1", signed_bytes("bench", topic, body), sig)
            t2 = time.perf_counter_ns()
            decode(body)
            t3 = time.perf_counter_ns()
            if why is not None:
                raise RuntimeError(f"{name}: a good signature refused ({why})")
            size = max(size, len(sig))
            ts["sign"].append((t1 - t0) / 1000)
            ts["verify"].append((t2 - t1) / 1000)
            ts["decode"].append((t3 - t2) / 1000)
        bad = bytes([body[0] ^ 1]) + body[1:]
        assert checker.check("R1", signed_bytes("bench", topic, bad), sig) == "signature"
        p = {k: (_pct(v, 0.5), _pct(v, 0.99)) for k, v in ts.items()}
        rows.append(
            [name, f"{len(body)}", f"{size}"]
            + [f"{x:.1f}" for k in ("sign", "verify", "decode") for x in p[k]]
            + [f"{p['verify'][0] / p['decode'][0]:.1f}", f"{p['verify'][1] / p['decode'][1]:.1f}"]
        )
    return rows


def _params(fleet: Path | None, name: str, kind: str, **kw: Any) -> ZenohParams:
    if kind == "plain":
        return ZenohParams("bench", **kw)
    assert fleet is not None
    if kind == "TLS only":
        acl = access_control_json("bench", FLEET)
        return ZenohParams("bench", tls=tls_files(fleet, name), access_control=acl, **kw)
    return ZenohParams("bench", **secure_transport(fleet, name, "robot", "bench", FLEET), **kw)


def ping(fleet: Path | None, n: int, kind: str = "plain") -> list[float]:
    """Half round trips (s) of a pose between R1 and R2 on loopback (``kind``: one of
    :data:`PING_KINDS`)."""
    scheme = "tcp" if kind == "plain" else "tls"
    ep = f"{scheme}/127.0.0.1:{_free_port()}"
    a = ZenohTransport(_params(fleet, "R1", kind, listen=(ep,)))
    b = ZenohTransport(_params(fleet, "R2", kind, connect=(ep,)))
    a.setup()
    b.setup()
    stop = threading.Event()

    def echo(m: Message) -> None:
        if m.sender == "R1":
            b.publish("pose", Pose("R2", m.time, x=1.0))

    b.subscribe("pose", echo)
    got: list[Message] = []
    a.subscribe("pose", lambda m: got.append(m) if m.sender == "R2" else None)

    def serve() -> None:
        while not stop.is_set():
            b.wait(0.05)
            b.deliver()

    server = threading.Thread(target=serve, daemon=True)
    server.start()
    try:
        deadline = time.monotonic() + 10
        i = 0
        while not got:
            if time.monotonic() > deadline:
                raise RuntimeError("the two sessions never met")
            a.publish("pose", Pose("R1", float(i)))
            i += 1
            a.wait(0.02)
            a.deliver()
        time.sleep(0.1)
        a.deliver()
        out = []
        for k in range(n):
            got.clear()
            t0 = time.perf_counter()
            a.publish("pose", Pose("R1", float(i + k)))
            while not got:
                a.wait(0.5)
                a.deliver()
            out.append((time.perf_counter() - t0) / 2)
        drops = {k: v for s in (a.stats(), b.stats()) for k, v in s["dropped"].items() if v}
        if any(k.startswith("auth:") for k in drops):
            raise RuntimeError(f"{kind} ping: samples dropped {drops}")
        return out
    finally:
        stop.set()
        server.join(2)
        b.shutdown()
        a.shutdown()


def _tail(text: str, n: int = 8) -> str:
    return "\n".join(f"      | {ln}" for ln in text.rstrip().splitlines()[-n:])


def team(fleet: Path | None, scale: float) -> tuple[dict[str, float], Counter[str], list[str]]:
    """One five-robot team run: latency figures (ms) from the nodes' reports, the ``auth:*``
    drops summed over the nodes, and what went wrong (nodes that failed, with their logs' last
    lines; goals missed)."""
    sc = load_scenario(SCENARIO, fast=True)
    params = TeamParams(
        str(resolve_scenario(SCENARIO)),
        time_scale=scale,
        fast=True,
        lease_ms=1000,
        secure=None if fleet is None else str(fleet),
    )
    result, codes, crew = run_team(sc, params, timeout=400)
    s = result.summary.to_dict()
    reports = s["distributed"]["nodes"]
    nodes = reports.values()
    problems = [
        f"node {r} exit {c}; its log ends:\n{_tail(crew.log(r))}"
        for r, c in codes.items()
        if c != 0
    ]
    reached = {g["goal"] for g in s["goals_reached"]}
    missed = sorted(set(sc.goal_names) - reached)
    if missed:
        problems.append(f"goals not reached: {missed}")
    auth: Counter[str] = Counter({f"auth:{k}": 0 for k in AUTH_DROPS})
    for n in nodes:
        auth.update({k: v for k, v in n.get("dropped", {}).items() if k.startswith("auth:")})
    # p99 over every message a node received in the run (pooled), and of its worst topic
    p99s = [n["latency_all_ms"]["p99"] for n in nodes]
    topic = [n["latency_worst_ms"]["p99"] for n in nodes]
    pose = [n["latency_ms"]["pose"]["p99"] for n in nodes if "pose" in n["latency_ms"]]
    p50s = [
        statistics.median(v["p50"] for v in n["latency_ms"].values() if v["p50"] is not None)
        for n in nodes
    ]
    figures = {
        "goals": float(len(reached)),
        "p99 worst node": max(p99s),
        "p99 median node": statistics.median(p99s),
        "worst topic p99, worst node": max(topic),
        "pose p99 worst node": max(pose),
        "p50 median node": statistics.median(p50s),
    }
    return figures, auth, problems


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default="sign,ping,team")
    ap.add_argument("--repeats", type=int, default=2, help="team runs of each kind")
    ap.add_argument("--pings", type=int, default=2000)
    ap.add_argument("--signs", type=int, default=2000, help="sign/verify/decode iterations")
    ap.add_argument("--scale", type=float, default=4.0)
    args = ap.parse_args()
    runs = args.runs.split(",")
    with tempfile.TemporaryDirectory(prefix="grammps-bench-fleet-") as tmp:
        fleet = Path(tmp)
        init_authority(fleet)
        for r in FLEET:
            issue(fleet, r)
        if "sign" in runs:
            print(
                f"signed samples (ECDSA P-256 / SHA-256), {args.signs} of each, "
                "per message (µs); peer: wire.decode of the same body:"
            )
            head = ["", "bytes", "sig", "sign p50", "p99", "verify p50", "p99"]
            head += ["decode p50", "p99", "ver/dec p50", "p99"]
            widths = [26, 6, 4, 9, 7, 11, 7, 11, 7, 12, 6]
            fmt = " ".join(f"{{:{'<' if i == 0 else '>'}{w}}}" for i, w in enumerate(widths))
            print(fmt.format(*head))
            for row in sign(fleet, args.signs):
                print(fmt.format(*row), flush=True)
        if "ping" in runs:
            print(f"pose ping-pong, half round trip, {args.pings} each (ms):")
            print(f"{'':16} {'p50':>7} {'p99':>7}")
            res: dict[str, list[float]] = {k: [] for k in PING_KINDS}
            for _ in range(2):
                for kind in PING_KINDS:
                    res[kind].extend(ping(None if kind == "plain" else fleet, args.pings, kind))
            q = {k: (1000 * _pct(xs, 0.5), 1000 * _pct(xs, 0.99)) for k, xs in res.items()}
            for kind, (p50, p99) in q.items():
                print(f"{kind:16} {p50:7.3f} {p99:7.3f}")
            for label, hi, lo in (
                ("TLS cost", "TLS only", "plain"),
                ("signature cost", "TLS + sig", "TLS only"),
                ("secure cost", "TLS + sig", "plain"),
            ):
                d50, d99 = q[hi][0] - q[lo][0], q[hi][1] - q[lo][1]
                note = "   (goal: p99 <= +1 ms)" if label == "secure cost" else ""
                print(f"{label:16} {d50:+7.3f} {d99:+7.3f}{note}")
        if "team" in runs:
            rows: dict[str, list[dict[str, float]]] = {"plain": [], "secure": []}
            auth: dict[str, Counter[str]] = {"plain": Counter(), "secure": Counter()}
            problems: list[str] = []
            for i in range(args.repeats):
                for kind in ("plain", "secure"):
                    f = None if kind == "plain" else fleet / f"team{i}"
                    figures, drops, bad = team(f, args.scale)
                    rows[kind].append(figures)
                    auth[kind].update(drops)
                    problems += [f"{kind} run {i + 1}: {b}" for b in bad]
                    print(f"  {kind} run {i + 1}: {figures}", flush=True)
                    for b in bad:
                        print(f"  !! {kind} run {i + 1}: {b}", flush=True)
            print(
                f"{SCENARIO}, 5 nodes, full topology, time scale {args.scale:g}, "
                f"{args.repeats} run(s) each, median of runs (ms); secure = TLS + access "
                "control + signed samples:"
            )
            keys = [k for k in rows["plain"][0] if k != "goals"]
            print(f"{'':28} {'plain':>8} {'secure':>8} {'secure cost':>12}")
            med = {k: {kind: statistics.median(r[k] for r in rs) for kind, rs in rows.items()}
                   for k in keys}  # fmt: skip
            for k in keys:
                p, s = med[k]["plain"], med[k]["secure"]
                print(f"{k:28} {p:8.2f} {s:8.2f} {s - p:+12.2f}")
            dw = med["p99 worst node"]["secure"] - med["p99 worst node"]["plain"]
            dm = med["p99 median node"]["secure"] - med["p99 median node"]["plain"]
            print(
                f"pooled p99 (latency_all_ms), secure - plain: worst node {dw:+.2f} ms, "
                f"median node {dm:+.2f} ms   (goal: <= 1 ms more)"
            )
            for kind in ("plain", "secure"):
                shown = ", ".join(f"{k} {v}" for k, v in sorted(auth[kind].items()))
                print(f"auth drops over the nodes, {kind} runs: {shown or 'none'}")
            goals = {kind: [int(r["goals"]) for r in rs] for kind, rs in rows.items()}
            n_goals = len(load_scenario(SCENARIO, fast=True).goal_names)
            every = all(g == n_goals for gs in goals.values() for g in gs)
            print(
                f"goals reached per run: {goals} "
                f"(all {n_goals} in every run: {'yes' if every else 'NO'})"
            )
            if problems:
                print("PROBLEMS:\n" + "\n".join(f"  {p}" for p in problems))


if __name__ == "__main__":
    main()
