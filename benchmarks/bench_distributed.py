"""Benchmark: a five-robot mission run as five `grammps node` processes on loopback.

Runs ``five-omni`` (``--fast``) as a team (``grammps.node.launch.run_team``) and prints:

* ``clean``: per node, message latency p50/p99/p99.9/max over every message it received in
  the whole run, all topics together (ms, sender's stamp to arrival), messages and bytes
  sent per second, drops; then per topic the worst node's p99 (over the topic's last 2,048
  samples); and the map-change bytes every
  node sent against sending each raw perception window (one byte a fine cell of the sensor's
  square window, per look);
* ``kill``: a robot SIGKILLed after three visits: wall seconds from the kill to the token's
  drop reaching the leader's process (``robot_lost``'s ``detected``, stamped on Zenoh's
  thread), and to the ``robot_lost`` event going out (after the re-plan);
* ``hang``: a robot SIGSTOPped (lease ``--lease-ms``) and resumed 3 s later: the same from
  the stop;
* ``leader``: the leader SIGKILLed: seconds from the kill to the new leader's first plan (its
  assignments go out with it).

Run: ``python benchmarks/bench_distributed.py [--scale 4] [--lease-ms 1000]
[--runs clean,kill,hang,leader]``.
The peer for latency is ``bench_wire.py``'s in-process JSON ping-pong.
"""

from __future__ import annotations

import argparse
import signal
import time
from typing import Any

from grammps.cli.node_cmd import load_scenario
from grammps.node.launch import Recorder, Team, TeamParams, run_team
from grammps.sim.scenario import resolve_scenario

SCENARIO = "five-omni"


class _Signal:
    def __init__(self, robot: str | None, sig: int, after: int) -> None:
        self.robot, self.sig, self.after = robot, sig, after
        self.at: float | None = None
        self.resumed = False

    def __call__(self, team: Team, rec: Recorder) -> None:
        if self.robot is None:
            return
        if self.at is None:
            if rec.state is not None and len(rec.state.visits) >= self.after:
                self.at = time.time()
                team.signal(self.robot, self.sig)
        elif self.sig == signal.SIGSTOP and not self.resumed and time.time() - self.at >= 3.0:
            # three leases on: it rejoins the mission (resumed only after the others had
            # ended, it would drive on alone until max_time, as a robot cut off does)
            self.resumed = True
            team.signal(self.robot, signal.SIGCONT)


def _run(scale: float, lease_ms: int, act: _Signal) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    sc = load_scenario(SCENARIO, fast=True)
    params = TeamParams(
        str(resolve_scenario(SCENARIO)), time_scale=scale, fast=True, lease_ms=lease_ms
    )
    result, _codes, _team = run_team(sc, params, timeout=400, on_tick=act)
    s = result.summary.to_dict()
    return s, result.events


def _first(events: list[dict[str, Any]], pred: Any) -> dict[str, Any] | None:
    return next((e for e in sorted(events, key=lambda e: e.get("wall", 0)) if pred(e)), None)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=4.0)
    ap.add_argument("--lease-ms", type=int, default=1000)
    ap.add_argument("--runs", default="clean,kill,hang,leader")
    args = ap.parse_args()
    runs = args.runs.split(",")
    if "clean" in runs:
        s, _ = _run(args.scale, args.lease_ms, _Signal(None, 0, 0))
        nodes = s["distributed"]["nodes"]
        print(
            f"{SCENARIO}, 5 nodes, full topology, time scale {args.scale:g}: completed "
            f"{s['completed']}, {len(s['goals_reached'])} goals, mission {s['mission_time']} s"
        )
        print(
            f"{'node':5} {'msgs':>6} {'p50 ms':>7} {'p99 ms':>7} {'p99.9':>7} {'max ms':>7} "
            f"{'msg/s':>6} {'bytes/s':>8} drops"
        )
        for r, n in nodes.items():
            a = n["latency_all_ms"]  # every message the node received, the whole run
            print(
                f"{r:5} {a['count']:6d} {a['p50']:7.2f} {a['p99']:7.2f} {a['p999']:7.2f} "
                f"{a['max']:7.2f} {n['sent_per_s']:6.1f} {n['sent_bytes_per_s']:8.0f} "
                f"{n['dropped']}"
            )
        worst = max(n["latency_all_ms"]["p99"] for n in nodes.values())
        print(f"p99 over all messages, worst node: {worst:.2f} ms (goal <= 5 ms)")
        for topic in ("pose", "map", "status", "assign", "state", "votes"):
            vals = [
                v["p99"]
                for n in nodes.values()
                for t, v in n["latency_ms"].items()
                if t.split("/")[0] == topic and v["p99"] is not None
            ]
            if vals:  # over the last latency_window samples of the topic
                print(f"{topic:7} p99 (worst node): {max(vals):8.2f} ms")
        sent_map = raw = 0
        for r in nodes:
            rep = s["distributed"]["nodes"][r]
            sent_map += rep.get("map_bytes", 0)
            raw += rep.get("raw_bytes", 0)
        if sent_map:
            print(f"map changes {sent_map} B, raw windows {raw} B: {raw / sent_map:.0f}x smaller")
    for kind, robot, sig in (
        ("kill", "R3", signal.SIGKILL),
        ("hang", "R4", signal.SIGSTOP),
        ("leader", "R1", signal.SIGKILL),
    ):
        if kind not in runs:
            continue
        act = _Signal(robot, sig, 3)
        s, events = _run(args.scale, args.lease_ms, act)
        assert act.at is not None
        if kind == "leader":
            e = _first(
                events, lambda e: e["event"] == "plan" and e.get("reason") == "leader_change"
            )
            what = "leader death -> next plan"
        else:
            e = _first(
                events, lambda e, r=robot: e["event"] == "robot_lost" and e.get("robot") == r
            )
            what = f"{kind} of {robot} -> token drop at the leader"
            if e is not None:
                print(
                    f"{kind} of {robot} -> robot_lost out (after the re-plan): "
                    f"{round(e['wall'] - act.at, 3)} s"
                )
        took = None if e is None else e.get("detected", e["wall"]) - act.at
        print(
            f"{what}: {took if took is None else round(took, 3)} s (lease {args.lease_ms} ms); "
            f"completed {s['completed']}, {len(s['goals_reached'])} goals, "
            f"leader changes {s['leader_changes']}"
        )


if __name__ == "__main__":
    main()
