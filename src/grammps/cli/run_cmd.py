"""``grammps run [SCENARIO] [--out DIR] [--json] [--seed N]``: a whole mission in simulation.

SCENARIO is a scenario file or the name of a shipped scenario (``--list`` names them); without
it the built-in default runs. While it runs a progress bar shows the simulated time and the goals
reached (on stderr); at the end a summary table (or, with ``--json``, the run summary JSON) is
printed, and ``final.png``, ``run.gif``, ``events.jsonl`` and ``summary.json`` are written to
``--out DIR`` (default ``./grammps-out``). Exit status: 0 completed, 1 not completed, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from grammps.sim.loop import NullObserver, Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, resolve_scenario, shipped_scenarios

__all__ = ["DEFAULT_SCENARIO", "add_arguments", "run", "write_outputs"]

#: the scenario ``grammps run`` runs when none is named
DEFAULT_SCENARIO = "five-omni"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``grammps run``."""
    parser.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO",
        help=f"a scenario file, or the name of a shipped scenario (default: {DEFAULT_SCENARIO})",
    )
    parser.add_argument(
        "--out", metavar="DIR", help="where to write the figures and logs (default: ./grammps-out)"
    )
    parser.add_argument("--json", action="store_true", help="print the run summary as JSON")
    parser.add_argument("--seed", type=int, help="seed (random clutter, annealing)")
    parser.add_argument("--no-gif", action="store_true", help="do not render the animation")
    parser.add_argument("--no-files", action="store_true", help="write no files at all")
    parser.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    parser.add_argument(
        "--fast", action="store_true", help="coarser time steps and shorter plans (quick checks)"
    )


class _ProgressObserver(NullObserver):
    def __init__(self, progress: Progress, task: Any) -> None:
        self.progress = progress
        self.task = task
        self.reached = 0

    def on_event(self, event: dict[str, Any]) -> None:
        if event.get("event") == "goal_reached":
            self.reached += 1

    def on_step(self, sim: Simulation) -> None:
        if sim.steps % 10:
            return
        todo = sum(len(v) for v in sim.base.routes.values())
        self.progress.update(
            self.task,
            completed=self.reached,
            total=max(1, self.reached + todo),
            sim_time=f"{sim.time:7.1f}",
        )


def _list() -> int:
    for name, path in shipped_scenarios().items():
        sc = SimScenario.load(path)
        first = (sc.description or "").strip().split(". ")[0]
        print(f"{name:24s} {first}")
    return 0


def write_outputs(result: RunResult, out: Path, *, gif: bool = True) -> dict[str, Path]:
    """Write ``summary.json``, ``events.jsonl``, ``final.png`` and (``gif``) ``run.gif``."""
    from grammps.viz import save_animation, save_figure

    out.mkdir(parents=True, exist_ok=True)
    files = {
        "summary": out / "summary.json",
        "events": out / "events.jsonl",
        "figure": out / "final.png",
    }
    files["summary"].write_text(json.dumps(result.summary, indent=2) + "\n", encoding="utf-8")
    with files["events"].open("w", encoding="utf-8") as fh:
        for e in result.events:
            fh.write(json.dumps(e) + "\n")
    save_figure(result, files["figure"])
    if gif and result.frames:
        files["animation"] = save_animation(result, out / "run.gif")
    return files


def _table(result: RunResult) -> Table:
    s = result.summary
    t = Table(title=f"{s['scenario']}: {'completed' if s['completed'] else 'NOT completed'}")
    t.add_column("robot")
    t.add_column("goals reached", justify="left")
    t.add_column("distance (m)", justify="right")
    t.add_column("state")
    for rec in result.robots:
        goals = [
            f"{g['goal']}@{g['time']:.0f}s" for g in s["goals_reached"] if g["robot"] == rec.name
        ]
        state = "failed" if rec.name in s["failed_robots"] else result.states.get(rec.name, "")
        t.add_row(rec.name, " ".join(goals) or "-", f"{s['distance'][rec.name]:.1f}", state)
    counts = s.get("event_counts", {})
    t.caption = (
        f"mission time {s['mission_time']:.1f} s · {s['replans']} plans · "
        f"reorders {counts.get('reorder', 0)} · trades {counts.get('trade', 0)} · "
        f"takeovers {counts.get('takeover', 0)} · "
        f"unreachable: {', '.join(s['unreachable']) or 'none'} · "
        f"collisions {s['collisions']} · {s['sim_time'] / max(s['wall_time'], 1e-9):.0f}x real time"
    )
    return t


def run(args: argparse.Namespace) -> int:
    """Run the scenario; exit status 0 when the mission was completed, else 1."""
    if args.list:
        return _list()
    path = resolve_scenario(args.scenario or DEFAULT_SCENARIO)
    scenario = SimScenario.load(path)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    if args.fast:
        scenario = scenario.with_sim(
            dt=max(scenario.sim.dt, 0.25), plan_time_limit=min(scenario.sim.plan_time_limit, 0.1)
        )
    err = Console(stderr=True)
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} goals"),
        TextColumn("t = {task.fields[sim_time]} s"),
        TimeElapsedColumn(),
        console=err,
        transient=False,
    )
    task = progress.add_task(scenario.name, total=None, sim_time="    0.0")
    sim = Simulation(
        scenario, observers=[_ProgressObserver(progress, task)], record_frames=not args.no_files
    )
    with progress:
        result = sim.run()
        progress.update(
            task,
            completed=len(result.summary["goals_reached"]),
            total=max(1, len(result.summary["goals_reached"])),
            sim_time=f"{result.sim_time:7.1f}",
        )
    if not args.no_files:
        out = Path(args.out) if args.out else Path("grammps-out")
        t0 = time.perf_counter()
        files = write_outputs(result, out, gif=not args.no_gif)
        result.timing["rendering"] = time.perf_counter() - t0
        names = ", ".join(p.name for p in files.values())
        err.print(f"wrote {names} to {out.resolve()}")
    if args.json:
        sys.stdout.write(json.dumps(result.summary, indent=2) + "\n")
    else:
        Console().print(_table(result))
    return 0 if result.completed else 1
