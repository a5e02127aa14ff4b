"""Simulated time per wall second as the fleet grows: generated five-omni-like scenarios, each
run by this tree and by an earlier version of grammps (the peer), with peak memory and where the
wall time goes (issue 24, "Scale").

Run: ``python benchmarks/bench_scale.py [--sizes 5x18,10x40,20x80|all] [--peer COMMIT|none]
[--seed N] [--repeat N] [--timeout S] [--out DIR] [--json FILE]``

The scenarios come from one generator, :func:`scenario` ``(m, n, seed)``: ``m`` omnidirectional
robots at 1.5 m/s and ``n`` goals in a square world with a field of rocks nobody has seen
(``world.clutter``, no prior), the mission ``(R1 | ... | Rm)(G1 & ... & Gn)``, five-omni's
simulation parameters. The world's side is the issue's for its three sizes (50 m for 5 x 18,
80 m for 10 x 40, 120 m for 20 x 80) and grows as ``sqrt(n)`` from 20 x 80 beyond them
(190 m for 50 x 200, 268 m for 100 x 400); the rocks' count grows with the area (70, 180, 400,
then 400 per 120 m x 120 m: 1003 and 1995). Robots stand along the left edge, in more columns
when the edge would put them closer than 6 m; goals are drawn at random (fixed seed) at least
7 m right of the starts and 0.6 of their mean spacing apart; the rocks keep clear of every
start and goal (the simulator's clutter, 2.5 m). ``sim.frame_period`` is 60 s: no frames are
recorded here, and the scenario's memory estimate counts the frames an animation would keep.
Each scenario file is written once per size and both sides load the same file.

Every run is a fresh subprocess (``PYTHONPATH`` this tree's ``src`` or the peer's): it runs a
tiny generated scenario once (numba's cached kernels load, first plans), then loads the
scenario (``load s``, validation, not in the run) and runs ``Simulation(sc,
record_frames=False).run()`` once, timed. ``wall s`` is the whole run, setup included (world,
path planners' first fields, first plan); ``loop s`` leaves the setup out; ``x real`` and
``x loop`` are simulated time over them. ``peak MiB`` is the child's peak resident memory
while it loads and runs the scenario (``VmHWM``, restarted after the warm-up through
``/proc/self/clear_refs`` so that compiling a fresh tree's numba kernels does not count; what
Python, numpy, numba and the warm-up hold is in it: ``base MiB``, the resident memory after the
warm-up). The parts (``grammps.sim.loop.TIMED_PARTS``) are seconds and shares of the run's
wall time. ``peer/ours`` is the peer's seconds over ours. With ``--repeat N`` each side runs N
times (N subprocesses) and the table shows the run of median wall time, and every run's wall
time, mission time and goals.

The peer is the simulator of an earlier commit (default ``329174f``, the project before this
issue's work), extracted once into the temporary folder (``bench_sim.peer_tree``). A scenario a
side refuses (its limits: world cells, memory estimate, drawing work) is reported with the
reason, not run. ``plans (at the cap)`` counts the mission plans and those that ran into
``sim.plan_time_limit`` (2 s; within 5 % of it): such plans depend on the clock. Even without
them, runs of 20 x 80 in different processes differ (when this benchmark was written: the
first plan's routes differ, its min-max cost equal to 1e-14; mission times 131.2 to 150.0 s
over ten runs of a173480, 131.2 to 133.6 s over four of 329174f, every goal reached), so
compare mission times over ``--repeat`` runs. The smaller sizes gave the same mission in every
process. The issue's goals: 20 x 80 at >= 20 x real time and 100 x 400 at >= 1 x real time
(setup included), a peak of at most 2 GiB; each table marks them met or not met for ours. When
this benchmark was written both sides refused 100 x 400 (drawing the rocks: 7.1e9 cell visits,
the limit 5e9; the grids' estimate, a D* Lite per goal: 6.7 GiB, the limit 2 GiB). The machine
is usually shared: wall times carry +-20 % or more.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sim import peer_tree, run_on_tree

PEER_COMMIT = "329174f"
DEFAULT_SIZES = "5x18,10x40,20x80"
ALL_SIZES = "5x18,10x40,20x80,50x200,100x400"
#: the issue's goals: x real time (setup included) for a size, and the peak memory at every size
X_REAL_GOALS = {(20, 80): 20.0, (100, 400): 1.0}
PEAK_GOAL = 2 * 2**30
#: the world's side (m) and rocks of the issue's sizes, by number of goals
SIDES = {18: 50.0, 40: 80.0, 80: 120.0}
ROCKS = {50.0: 70, 80.0: 180, 120.0: 400}
SPEED = 1.5
#: robots along the left edge: the first column's x, between columns, the least spacing
EDGE_X, COLUMN_GAP, MIN_SPACING = 3.0, 6.0, 6.0
#: goals at least this far right of the last column of robots and this far from the border
GOAL_OFFSET, GOAL_MARGIN = 7.0, 2.0
WARMUP = (2, 4)

#: what a child runs: warm-up, load, one timed run; prints one JSON object on its last line
_CHILD = r"""
import json, sys, time
import grammps
from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario
try:
    from grammps.sim.loop import TIMED_PARTS
except ImportError:
    TIMED_PARTS = ()
try:
    from grammps.errors import InputError
except ImportError:
    InputError = ValueError

def status(key):
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None

def reset_peak():
    try:  # Linux >= 4.0: VmHWM restarts from the current resident size
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False

def hwm():
    peak = status("VmHWM")
    if peak is None:
        import resource
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return peak

path, warm = sys.argv[1], sys.argv[2]
out = {"grammps": grammps.__file__}
t0 = time.perf_counter()
Simulation(SimScenario.load(warm), record_frames=False).run()
out["warmup"] = time.perf_counter() - t0
out["base"] = status("VmRSS") or hwm()
out["peak_reset"] = reset_peak()
t0 = time.perf_counter()
try:
    sc = SimScenario.load(path)
except InputError as exc:
    out["refused"] = str(exc)
    print(json.dumps(out))
    sys.exit(0)
out["load"] = time.perf_counter() - t0
t0 = time.perf_counter()
res = Simulation(sc, record_frames=False).run()
out["wall"] = time.perf_counter() - t0
out["peak"] = hwm()
s = res.summary
out.update(sim_time=res.sim_time, mission_time=s["mission_time"], completed=s["completed"],
           goals=len(s["goals_reached"]), setup=res.timing.get("setup", 0.0),
           parts={p: res.timing.get(p, 0.0) for p in TIMED_PARTS},
           collisions=s.get("collisions"))
plans = [e.get("plan_seconds") or 0.0 for e in res.events if e.get("event") == "plan"]
cap = sc.sim.plan_time_limit
out.update(plans=len(plans), plan_max=max(plans, default=0.0),
           plans_at_cap=sum(x >= 0.95 * cap for x in plans), plan_cap=cap)
print(json.dumps(out))
"""


# -- the generator ---------------------------------------------------------------------------


def world_side(n: int) -> float:
    """The world's side (m) for ``n`` goals: the issue's, else ``sqrt(n)`` from 20 x 80's."""
    return SIDES.get(n, float(round(SIDES[80] * math.sqrt(n / 80))))


def rock_count(side: float) -> int:
    """Rocks in a ``side`` x ``side`` world: the issue's, else 400 per 120 m x 120 m."""
    return ROCKS.get(side, round(ROCKS[120.0] * (side / 120.0) ** 2))


def _starts(m: int, side: float) -> list[tuple[float, float]]:
    """Robots along the left edge, evenly spaced, in as many columns as keep them 6 m apart."""
    per_column = max(1, int(side // MIN_SPACING))
    columns = -(-m // per_column)
    out: list[tuple[float, float]] = []
    for j in range(columns):
        k = len(range(j, m, columns))  # robots in this column
        out += [(EDGE_X + COLUMN_GAP * j, round((i + 0.5) * side / k, 2)) for i in range(k)]
    return out


def _goals(n: int, side: float, x_min: float, seed: int, m: int) -> list[tuple[float, float]]:
    """``n`` random places in ``[x_min, side - 2] x [2, side - 2]``, apart from each other."""
    rng = np.random.default_rng([seed, m, n])
    lo_x, hi = x_min, side - GOAL_MARGIN
    lo_y = GOAL_MARGIN
    gap = 0.6 * math.sqrt((hi - lo_x) * (hi - lo_y) / max(1, n))
    out: list[tuple[float, float]] = []
    tries = 0
    while len(out) < n:
        tries += 1
        if tries > 200 * n:  # packed too tight for this gap: relax it, keep what was placed
            gap, tries = 0.9 * gap, 0
        x, y = round(float(rng.uniform(lo_x, hi)), 1), round(float(rng.uniform(lo_y, hi)), 1)
        if all(math.dist((x, y), p) >= gap for p in out):
            out.append((x, y))
    return out


def scenario(m: int, n: int, seed: int) -> dict[str, Any]:
    """A five-omni-like scenario: ``m`` omni robots, ``n`` goals, rocks nobody has seen.

    A pure function of its arguments (the data ``SimScenario.from_data`` validates, and the
    file format). See the module docstring for the world's side, the rocks, the starts and
    the goals.
    """
    side = world_side(n)
    starts = _starts(m, side)
    x_min = max(x for x, _ in starts) + GOAL_OFFSET
    goals = _goals(n, side, x_min, seed, m)
    robots = " | ".join(f"R{i + 1}" for i in range(m))
    targets = " & ".join(f"G{j + 1}" for j in range(n))
    return {
        "name": f"scale-{m}x{n}",
        "description": (
            f"{m} omnidirectional robots, {n} goals, {rock_count(side)} rocks nobody has seen in "
            f"a {side:g} m world (bench_scale.py, seed {seed})"
        ),
        "seed": seed,
        "world": {
            "size": [side, side],
            "resolution": 0.25,
            "clutter": {"count": rock_count(side), "radius": [0.5, 1.6], "clearance": 2.5},
        },
        "robots": [
            {"name": f"R{i + 1}", "position": [x, y], "heading": 0, "kind": "omni", "speed": SPEED}
            for i, (x, y) in enumerate(starts)
        ],
        "goals": [{"name": f"G{j + 1}", "position": [x, y]} for j, (x, y) in enumerate(goals)],
        "mission": f"({robots})({targets})",
        "sim": {
            "map_resolution": 0.5,
            "goal_tolerance": 0.8,
            "mission_period": 6.0,
            "path_period": 1.0,
            "caution": 0.75,
            "frame_period": 60.0,
        },
    }


def write_scenario(m: int, n: int, seed: int, folder: Path) -> Path:
    """The scenario written as a YAML file in ``folder``."""
    path = folder / f"scale-{m}x{n}-seed{seed}.yaml"
    path.write_text(yaml.safe_dump(scenario(m, n, seed), sort_keys=False, width=100))
    return path


# -- the runs --------------------------------------------------------------------------------


def run_child(src: Path, path: Path, warm: Path, timeout: float) -> dict[str, Any]:
    """One measured run in a fresh subprocess on the tree ``src``: its JSON, or an error."""
    try:
        res = run_on_tree(src, _CHILD, [str(path), str(warm)], timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"still running after {timeout:g} s (killed)"}
    if res.returncode != 0:
        return {"error": f"exit {res.returncode}: {res.stderr.strip()[-400:]}"}
    out: dict[str, Any] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def measure(src: Path, path: Path, warm: Path, repeat: int, timeout: float) -> dict[str, Any]:
    """``repeat`` runs; the one of median wall time (or the first refusal or error)."""
    runs = []
    for _ in range(repeat):
        r = run_child(src, path, warm, timeout)
        if "wall" not in r:
            return r
        runs.append(r)
    best = dict(sorted(runs, key=lambda r: r["wall"])[len(runs) // 2])
    best["walls"] = [r["wall"] for r in runs]
    best["missions"] = [r["mission_time"] for r in runs]
    best["all_goals"] = [r["goals"] for r in runs]
    return best


# -- the tables ------------------------------------------------------------------------------


def _f(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def _derived(r: dict[str, Any]) -> dict[str, Any]:
    if "wall" not in r:
        return {}
    loop = max(r["wall"] - r["setup"], 1e-9)
    return {
        "loop": loop,
        "x_real": r["sim_time"] / r["wall"],
        "x_loop": r["sim_time"] / loop,
    }


def table(m: int, n: int, seed: int, ours: dict[str, Any], peer: dict[str, Any] | None) -> str:
    """One size: ours, the peer, peer/ours; the issue's goals for this size."""
    side = world_side(n)
    lines = [f"== {m} x {n}: {side:g} m, {rock_count(side)} rocks, seed {seed} =="]
    sides = [("ours", ours)] + ([("peer", peer)] if peer is not None else [])
    for name, r in sides:
        if "refused" in r:
            lines.append(f"{name}: refused the scenario: " + r["refused"].replace("\n", " | "))
        elif "error" in r:
            lines.append(f"{name}: " + r["error"].replace("\n", " | "))
    ok = [(name, r) for name, r in sides if "wall" in r]
    if ok:
        d = {name: _derived(r) for name, r in ok}
        both = len(ok) == 2
        head = f"{'':22s}" + "".join(f"{name:>16s}" for name, _ in ok)
        head += f"{'peer/ours':>11s}" if both else ""
        lines += [head, "-" * len(head)]

        def row(label: str, cells: list[str], ratio: str = "") -> None:
            lines.append(
                f"{label:22s}"
                + "".join(f"{c:>16s}" for c in cells)
                + (f"{ratio:>11s}" if both else "")
            )

        def timed(label: str, get: Any, share: bool = False) -> None:
            vals = [get(r, d[name]) for name, r in ok]
            cells = []
            for (_, r), v in zip(ok, vals, strict=True):
                text = f"{v:.2f}"
                if share:
                    text += f" ({100 * v / max(r['wall'], 1e-12):4.1f} %)"
                cells.append(text)
            ratio = f"{vals[1] / vals[0]:.2f}x" if both and vals[0] > 0 else ""
            row(label, cells, ratio)

        row("mission s", [f"{r['mission_time']:.1f}" for _, r in ok])
        row("goals", [f"{r['goals']}/{n}" for _, r in ok])
        row("completed", ["yes" if r["completed"] else "NO" for _, r in ok])
        row("collisions", [str(r.get("collisions")) for _, r in ok])
        row("plans (at the cap)", [f"{r['plans']} ({r['plans_at_cap']})" for _, r in ok])
        row("longest plan s", [f"{r['plan_max']:.2f}" for _, r in ok])
        timed("wall s (run)", lambda r, _: r["wall"])
        timed("setup s", lambda r, _: r["setup"], share=True)
        timed("loop s (no setup)", lambda _, x: x["loop"])
        row("x real", [f"{d[name]['x_real']:.2f}" for name, _ in ok])
        row("x loop", [f"{d[name]['x_loop']:.2f}" for name, _ in ok])
        timed("load s (not in run)", lambda r, _: r["load"])
        row("peak MiB", [f"{r['peak'] / 2**20:.0f}" for _, r in ok])
        row("base MiB", [f"{r['base'] / 2**20:.0f}" for _, r in ok])
        for name, r in ok:
            if not r.get("peak_reset", False):
                lines.append(f"  ({name}: the peak could not be restarted: warm-up included)")
        if any(len(r.get("walls", ())) > 1 for _, r in ok):
            row("walls s, each run", [" ".join(f"{w:.1f}" for w in r["walls"]) for _, r in ok])
            row("missions s, each", [" ".join(f"{w:.1f}" for w in r["missions"]) for _, r in ok])
            row("goals, each run", [" ".join(str(g) for g in r["all_goals"]) for _, r in ok])
        parts = list(dict.fromkeys(p for _, r in ok for p in r["parts"]))
        for p in parts:
            timed(f"  {p}", lambda r, _, p=p: r["parts"].get(p, 0.0), share=True)
    goal = X_REAL_GOALS.get((m, n))
    x = _derived(ours).get("x_real")
    if goal is not None:
        verdict = "not measured" if x is None else "met" if x >= goal else "NOT MET"
        lines.append(f"goal x real >= {goal:g}: {verdict} (ours {_f(x, '.2f')})")
    peak = ours.get("peak") if x is not None else None
    verdict = "not measured" if peak is None else "met" if peak <= PEAK_GOAL else "NOT MET"
    mib = None if peak is None else peak / 2**20
    lines.append(f"goal peak <= 2 GiB: {verdict} (ours {_f(mib, '.0f')} MiB)")
    return "\n".join(lines)


def parse_sizes(text: str) -> list[tuple[int, int]]:
    """``5x18,10x40`` (or ``all``) as ``[(5, 18), (10, 40)]``."""
    out = []
    for item in (ALL_SIZES if text == "all" else text).split(","):
        try:
            m, n = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise SystemExit(f"--sizes: {item!r} is not ROBOTSxGOALS (e.g. 20x80)") from None
        if m < 1 or n < 1:
            raise SystemExit(f"--sizes: {item!r} needs at least one robot and one goal")
        out.append((m, n))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default=DEFAULT_SIZES, help=f"'all' is {ALL_SIZES}")
    ap.add_argument("--peer", default=PEER_COMMIT, help="commit of the peer, or 'none'")
    ap.add_argument("--seed", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=1, help="runs per size and side")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per run")
    ap.add_argument("--out", type=Path, help="keep the scenario files in this folder")
    ap.add_argument("--json", type=Path, help="write every measurement to this file")
    args = ap.parse_args()
    sizes = parse_sizes(args.sizes)
    ours_src = Path(__file__).resolve().parents[1] / "src"
    peer_src = None if args.peer == "none" else peer_tree(args.peer)
    print(f"ours: {ours_src}; peer: {args.peer} ({peer_src})", flush=True)
    records = []
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        warm = write_scenario(*WARMUP, args.seed, folder)
        for m, n in sizes:
            path = write_scenario(m, n, args.seed, folder)
            ours = measure(ours_src, path, warm, args.repeat, args.timeout)
            peer = (
                None
                if peer_src is None
                else measure(peer_src, path, warm, args.repeat, args.timeout)
            )
            print(table(m, n, args.seed, ours, peer) + "\n", flush=True)
            records.append({"size": [m, n], "file": str(path), "ours": ours, "peer": peer})
    if args.json is not None:
        args.json.write_text(json.dumps(records, indent=1))
    dev = [r for r in records if "grammps" in r["ours"]]
    if dev and not str(dev[0]["ours"]["grammps"]).startswith(str(ours_src)):
        print(f"warning: ours imported {dev[0]['ours']['grammps']}, not {ours_src}")


if __name__ == "__main__":
    main()
