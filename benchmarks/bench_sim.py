"""Simulated time per wall second for every shipped scenario, and where the wall time goes.

Run: ``python benchmarks/bench_sim.py [--repeat N] [--no-render] [SCENARIO ...]``

``x real`` is simulated time over the wall time of the whole run (setup included: world,
path planners' first fields, first plan); ``x loop`` leaves the setup out. Each scenario runs
once to warm up (numba's cached kernels load, the planner's first plan), then
``--repeat`` times; the table gives the median. The parts: mission planner, path planners (map
repair, votes), navigator (arc checks, vehicle), perception (ray casting, map updates), other
(transport, safety checks, recording), and rendering (``final.png`` and the GIF, timed apart:
they are not part of the simulation). ``same`` tells whether every run of the scenario (the
warm-up included) gave the same summary and events, wall times left out: runs are meant to be
reproducible. The issue's goal: the five-robot, 18-goal scenario at >= 50 x real time without
rendering.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, shipped_scenarios

PARTS = ("mission planner", "path planners", "navigator", "perception", "other")
GOALS = {"five-omni": 50.0}


def _once(sc: SimScenario, frames: bool) -> tuple[RunResult, float]:
    t0 = time.perf_counter()
    res = Simulation(sc, record_frames=frames).run()
    return res, time.perf_counter() - t0


def _record(res: RunResult) -> str:
    summary = {k: v for k, v in res.summary.items() if k != "wall_time"}
    events = [{k: v for k, v in e.items() if k != "plan_seconds"} for e in res.events]
    return json.dumps([summary, events], sort_keys=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-render", action="store_true")
    args = ap.parse_args()
    names = args.scenarios or list(shipped_scenarios())
    head = (
        f"{'scenario':12s} {'sim s':>7s} {'wall s':>7s} {'x real':>7s} {'x loop':>7s} {'goal':>5s} "
        + " ".join(f"{p[:10]:>10s}" for p in PARTS)
        + f" {'render s':>9s} {'same':>5s}"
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
        ticks = sum(res.timing.get(p, 0.0) for p in PARTS)
        shares = [100.0 * res.timing.get(p, 0.0) / max(ticks, 1e-12) for p in PARTS]
        render = ""
        if not args.no_render:
            from grammps.viz import save_animation, save_figure

            rres, _ = _once(sc, True)
            with tempfile.TemporaryDirectory() as d:
                t0 = time.perf_counter()
                save_figure(rres, Path(d) / "final.png")
                save_animation(rres, Path(d) / "run.gif")
                render = f"{time.perf_counter() - t0:9.2f}"
        goal = GOALS.get(name)
        gtext = "" if goal is None else f"{goal:5.0f}"
        wall = statistics.median(walls)
        print(
            f"{name:12s} {res.sim_time:7.1f} {wall:7.2f} {res.sim_time / wall:7.1f} "
            f"{res.sim_time / max(wall - res.timing.get('setup', 0.0), 1e-9):7.1f} {gtext:>5s} "
            + " ".join(f"{s:9.1f}%" for s in shares)
            + f" {render:>9s} {'yes' if same else 'NO':>5s}"
        )


if __name__ == "__main__":
    main()
