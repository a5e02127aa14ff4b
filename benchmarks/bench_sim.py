"""Simulated time per wall second for every shipped scenario, where the wall time goes, and the
same runs by an earlier version of grammps (the peer).

Run: ``python benchmarks/bench_sim.py [--repeat N] [--no-render] [--peer COMMIT|none]
[SCENARIO ...]``

``x real`` is simulated time over the wall time of the whole run (setup included: world,
path planners' first fields, first plan); ``x loop`` leaves the setup out. Each scenario runs
once to warm up (numba's cached kernels load, the planner's first plan), then ``--repeat``
times; the table gives the median. The parts (``grammps.sim.loop.TIMED_PARTS``), as shares of
the whole wall time: perception (ray casting), map sharing (map updates made, heard, merged into
the shared map), path planning (map changes applied to the path planners, every cost settled
before a plan, paths for giving way), votes (the vote vectors and the path planners' repairs
they trigger), mission planner, navigator (stop-and-wait, the navigators' cycles), vehicle,
other (transport, safety checks, recording); rendering (``final.png`` and the GIF) is timed
apart, it is not part of the simulation. ``same`` tells whether every run of the scenario (the
warm-up included) gave the same summary and events, wall times left out: runs are meant to be
reproducible. ``mission s`` and ``goals`` are the run's mission time and goals reached.

The peer is the simulator of an earlier commit (default ``2c7e07c``, before the simulation's
plans stopped by iteration patience), run the same way in a subprocess on a tree extracted
once into the temporary folder (its numba kernels compile there the first time, then are
cached); ``vs peer`` is the peer's median wall time over ours. The issue's goal: the
five-robot, 18-goal scenario (``five-omni``, the default) at >= 50 x real time without
rendering, with mission results no worse than the peer's.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from grammps.sim.loop import TIMED_PARTS, Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, shipped_scenarios

GOALS = {"five-omni": 50.0}
PEER_COMMIT = "2c7e07c"

#: what the peer runs: warm-up, then ``repeat`` runs; prints one JSON object
_PEER = """
import json, statistics, sys, time
from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario, shipped_scenarios
name, repeat = sys.argv[1], int(sys.argv[2])
sc = SimScenario.load(shipped_scenarios()[name])
Simulation(sc, record_frames=False).run()
walls, res = [], None
for _ in range(repeat):
    t0 = time.perf_counter()
    res = Simulation(sc, record_frames=False).run()
    walls.append(time.perf_counter() - t0)
s = res.summary
print(json.dumps({"wall": statistics.median(walls), "sim_time": res.sim_time,
                  "mission_time": s["mission_time"], "goals": len(s["goals_reached"])}))
"""


def _once(sc: SimScenario, frames: bool) -> tuple[RunResult, float]:
    t0 = time.perf_counter()
    res = Simulation(sc, record_frames=frames).run()
    return res, time.perf_counter() - t0


def _record(res: RunResult) -> str:
    summary = {k: v for k, v in res.summary.items() if k != "wall_time"}
    events = [{k: v for k, v in e.items() if k != "plan_seconds"} for e in res.events]
    return json.dumps([summary, events], sort_keys=True)


def peer_tree(commit: str) -> Path:
    """The ``src`` folder of ``commit``, extracted once into the temporary folder."""
    root = Path(tempfile.gettempdir()) / f"grammps-peer-{commit}"
    src = root / "src"
    if not (src / "grammps").is_dir():
        repo = Path(__file__).resolve().parents[1]
        archive = subprocess.run(
            ["git", "-C", str(repo), "archive", commit, "src"], capture_output=True, check=True
        )
        root.mkdir(parents=True, exist_ok=True)
        subprocess.run(["tar", "-x", "-C", str(root)], input=archive.stdout, check=True)
    return src


def run_on_tree(
    src: Path, code: str, args: list[str], timeout: float
) -> subprocess.CompletedProcess[str]:
    """``python -c code args...`` in a fresh process importing grammps from the tree ``src``
    (its output captured; :class:`subprocess.TimeoutExpired` after ``timeout`` seconds)."""
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(src)},
        cwd=src.parent,
        timeout=timeout,
    )


def peer_run(src: Path, name: str, repeat: int, timeout: float) -> dict[str, float] | None:
    """The peer's median wall time and mission result for one scenario (None: it failed)."""
    try:
        res = run_on_tree(src, _PEER, [name, str(repeat)], timeout)
    except subprocess.TimeoutExpired:
        print(f"peer: {name!r} still running after {timeout} s", file=sys.stderr)
        return None
    if res.returncode != 0:
        print(f"peer: {name!r} failed: {res.stderr.strip()[-300:]}", file=sys.stderr)
        return None
    out: dict[str, float] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--peer", default=PEER_COMMIT, help="commit of the peer, or 'none'")
    ap.add_argument("--peer-timeout", type=float, default=600.0, help="seconds per scenario")
    args = ap.parse_args()
    names = args.scenarios or list(shipped_scenarios())
    src = None if args.peer == "none" else peer_tree(args.peer)
    short = {"perception": "percept", "map sharing": "map", "path planning": "paths",
             "mission planner": "mission", "navigator": "navig"}  # fmt: skip
    head = (
        f"{'scenario':12s} {'sim s':>6s} {'wall s':>6s} {'x real':>6s} {'x loop':>6s} "
        f"{'goal':>4s} "
        + " ".join(f"{short.get(p, p):>7s}" for p in TIMED_PARTS)
        + f" {'render':>6s} {'same':>4s} {'mission s':>9s} {'goals':>5s}"
        + (f" | {'peer s':>6s} {'peer x':>6s} {'vs peer':>7s} {'mission s':>9s} {'goals':>5s}")
    )
    print(head)
    print("-" * len(head))
    for name in names:
        sc = SimScenario.load(shipped_scenarios()[name])
        warm, _ = _once(sc, False)  # warm up
        runs = [_once(sc, False) for _ in range(args.repeat)]
        same = len({_record(r) for r, _ in runs} | {_record(warm)}) == 1
        walls = [w for _, w in runs]
        res, _ = sorted(runs, key=lambda r: r[1])[len(runs) // 2]
        total = sum(res.timing.get(p, 0.0) for p in TIMED_PARTS)
        shares = [100.0 * res.timing.get(p, 0.0) / max(total, 1e-12) for p in TIMED_PARTS]
        render = ""
        if not args.no_render:
            from grammps.viz import save_animation, save_figure

            rres, _ = _once(sc, True)
            with tempfile.TemporaryDirectory() as d:
                t0 = time.perf_counter()
                save_figure(rres, Path(d) / "final.png")
                save_animation(rres, Path(d) / "run.gif")
                render = f"{time.perf_counter() - t0:6.2f}"
        goal = GOALS.get(name)
        gtext = "" if goal is None else f"{goal:4.0f}"
        wall = statistics.median(walls)
        s = res.summary
        line = (
            f"{name:12s} {res.sim_time:6.1f} {wall:6.2f} {res.sim_time / wall:6.1f} "
            f"{res.sim_time / max(wall - res.timing.get('setup', 0.0), 1e-9):6.1f} {gtext:>4s} "
            + " ".join(f"{x:6.1f}%" for x in shares)
            + f" {render:>6s} {'yes' if same else 'NO':>4s}"
            + f" {s['mission_time']:9.1f} {len(s['goals_reached']):5d}"
        )
        peer = None if src is None else peer_run(src, name, args.repeat, args.peer_timeout)
        if peer is not None:
            line += (
                f" | {peer['wall']:6.2f} {peer['sim_time'] / peer['wall']:6.1f} "
                f"{peer['wall'] / wall:6.2f}x {peer['mission_time']:9.1f} {int(peer['goals']):5d}"
            )
        print(line, flush=True)


if __name__ == "__main__":
    main()
