"""``grammps run [SCENARIO] [--out DIR] [--json] [--seed N]``: a whole mission in simulation.

SCENARIO is a scenario file or the name of a shipped scenario (``--list`` names them); without
it the built-in default runs. While it runs a progress bar shows the simulated time and the goals
reached (on stderr); at the end a summary table (or, with ``--json``, the run summary JSON) is
printed, and ``final.png``, ``run.gif``, ``events.jsonl`` and ``summary.json`` are written to
``--out DIR`` (default ``./grammps-out``).

The output folder is checked before the run: it is created when missing, and must be a folder
this process can write (else exit 2 at once). The files are written into a hidden staging
folder inside it and then replace the previous run's all together (a ``run.gif`` this run does
not write is removed), so the folder never mixes two runs; an interrupted run, or one whose
files cannot be written (a full disk), leaves the previous files as they were. In that last
case the summary is still printed, with a message on stderr.

Exit status: 0 completed, 1 not completed, 2 bad input or results that could not be written.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import io
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from functools import partial
from pathlib import Path
from typing import Any, TextIO, cast

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from grammps.cli._common import COMPILING, warm_kernels
from grammps.errors import InputError
from grammps.sim.loop import NullObserver, Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario, resolve_scenario, shipped_scenarios

__all__ = [
    "DEFAULT_SCENARIO",
    "MAX_NEW_FOLDERS",
    "OUTPUT_FILES",
    "add_arguments",
    "prepare_output",
    "run",
    "write_outputs",
]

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
    _add_distributed_arguments(parser)
    parser.add_argument(
        "--serve",
        metavar="[HOST:]PORT",
        help="run at real time (times --time-scale) and serve the operator's console at "
        "http://HOST:PORT/ (HOST default 127.0.0.1; PORT 0 picks a free port; beyond "
        "loopback only over HTTPS: --tls-cert and --tls-key, with a login token)",
    )
    from grammps.cli.console_cmd import add_page_arguments

    add_page_arguments(parser)


# -- --distributed: one `grammps node` process per robot over Zenoh (grammps.node.launch) --------


def _add_distributed_arguments(parser: argparse.ArgumentParser) -> None:
    """``--distributed [--topology full|ring] [--time-scale X]``."""
    parser.add_argument(
        "--distributed",
        action="store_true",
        help="run one `grammps node` process per robot on loopback, over Zenoh",
    )
    parser.add_argument(
        "--topology",
        choices=("full", "ring"),
        default=None,
        help="with --distributed: every node linked to every other (full, default), or each "
        "to its two neighbours (ring)",
    )
    parser.add_argument(
        "--time-scale",
        type=float,
        default=None,
        metavar="X",
        help="with --distributed: mission seconds per wall second (default 4); with --serve: "
        "(default 1)",
    )
    parser.add_argument(
        "--secure",
        metavar="DIR",
        default=None,
        help="with --distributed: TLS links with mutual authentication and per-robot access "
        "control, with the fleet directory DIR (made, and missing certificates issued, when "
        "DIR has the authority's key or does not exist; see docs/security.md)",
    )


def _run_distributed(args: argparse.Namespace, out: Path, staging: Path | None) -> int:
    """``--distributed``: start the team, gather the result from the network, write it."""
    from grammps.cli.node_cmd import load_scenario
    from grammps.node.launch import TeamParams, run_team

    name = args.scenario or DEFAULT_SCENARIO
    scenario = load_scenario(name, seed=args.seed, fast=args.fast)
    params = TeamParams(
        str(resolve_scenario(name)),
        topology=args.topology or "full",
        time_scale=4.0 if args.time_scale is None else args.time_scale,
        seed=args.seed,
        fast=args.fast,
        secure=None if args.secure is None else str(Path(args.secure).absolute()),
    )
    err = _StderrConsole()
    err.print(
        f"{scenario.name}: {len(scenario.robots)} node processes ({params.topology} topology, "
        f"time scale {params.time_scale:g})",
        markup=False,
        highlight=False,
    )

    def compiling() -> None:
        err.print(f"{scenario.name}: {COMPILING}", markup=False, highlight=False)

    result, _codes, _team = run_team(scenario, params, on_compiling=compiling)
    return _report(args, result, out, staging, err)


class _BestEffortStream(io.TextIOBase):
    """A text stream that drops what it cannot write (a closed or full stderr): the progress
    bar and notes are worth less than the run, whose results must still be written."""

    def __init__(self, target: TextIO) -> None:
        super().__init__()
        self._target = target
        self.lost = False

    def write(self, text: str) -> int:
        if not self.lost:
            try:
                self._target.write(text)
            except OSError:
                self.lost = True  # nothing more is shown; the exit status still tells
        return len(text)

    def flush(self) -> None:
        if not self.lost:
            try:
                self._target.flush()
            except OSError:
                self.lost = True

    def isatty(self) -> bool:
        return self._target.isatty()

    def fileno(self) -> int:
        return self._target.fileno()

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return getattr(self._target, "encoding", None) or "utf-8"


class _StderrConsole(Console):
    """The progress bar's console, on stderr: a closed or full stderr silences it and the run
    goes on (rich's default would end the process before the results are written)."""

    def __init__(self) -> None:
        super().__init__(file=cast(TextIO, _BestEffortStream(sys.stderr)))

    def on_broken_pipe(self) -> None:
        self.quiet = True


class _StdoutConsole(Console):
    """The summary table's console: a closed stdout is an error for ``grammps.cli.main``
    (exit status 2, no traceback), not rich's ``SystemExit(1)``."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError(errno.EPIPE, os.strerror(errno.EPIPE))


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


def _list(as_json: bool) -> int:
    """The shipped scenarios, one a line (name, first sentence); with ``--json`` one object
    of name -> ``{"path", "description"}``."""
    listing: dict[str, dict[str, str]] = {}
    for name, path in shipped_scenarios().items():
        sc = SimScenario.load(path)
        listing[name] = {"path": str(path), "description": (sc.description or "").strip()}
    if as_json:
        print(json.dumps(listing, indent=2))
        return 0
    for name, entry in listing.items():
        print(f"{name:24s} {entry['description'].split('. ')[0]}")
    return 0


#: every file ``grammps run`` writes into its output folder, in the order they are put in place
#: (``summary.json`` last: when it is new, the whole set is)
OUTPUT_FILES = ("events.jsonl", "final.png", "run.gif", "summary.json")

_STAGING_PREFIX = ".grammps-run-"


def prepare_output(out: Path) -> Path:
    """Check that ``out`` can hold the results, before any run; return a staging folder in it.

    ``out`` is created when missing (with its parents). It must be a folder that this process
    can write: that is tested by creating the staging folder, a hidden temporary folder in
    ``out`` where :func:`write_outputs` writes the files before it puts them in place.

    Raises
    ------
    InputError
        ``out`` is a file (or ``/dev/null``), cannot be created, or cannot be written.
    """
    where = f"--out {_shorten(str(out))}"
    if "\0" in str(out):
        raise InputError(f"--out {str(out)!r}: a folder name cannot hold a NUL character")
    try:
        if out.exists() and not out.is_dir():
            raise InputError(f"{where}: exists and is not a folder; name a folder for the results")
    except OSError as exc:  # a name too long, a permission denied on the way
        raise InputError(f"{where}: cannot use the folder ({_reason(exc)})") from None
    try:
        _make_folders(out)
    except OSError as exc:
        raise InputError(f"{where}: cannot create the folder ({_reason(exc)})") from None
    for name in OUTPUT_FILES:
        if (out / name).is_dir():
            raise InputError(f"{where}: {name} is a folder there; it would be overwritten")
    try:
        return Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=out))
    except OSError as exc:
        raise InputError(f"{where}: cannot write in the folder ({_reason(exc)})") from None


#: the most folders ``--out`` may create (``a/b/c`` creates three when none exists)
MAX_NEW_FOLDERS = 32


def _make_folders(out: Path) -> None:
    """``mkdir -p`` of at most :data:`MAX_NEW_FOLDERS` levels, one at a time (no recursion;
    thousands of levels would be a tree that Python's own ``shutil.rmtree`` cannot delete).

    Raises
    ------
    InputError
        More folders would be created than that.
    OSError
        A folder cannot be created.
    """
    missing: list[Path] = []
    p = out
    while not p.exists():
        missing.append(p)
        if len(missing) > MAX_NEW_FOLDERS:
            raise InputError(
                f"--out {_shorten(str(out))}: would create more than {MAX_NEW_FOLDERS} "
                "nested folders; create the parent folder first"
            )
        if p.parent == p:
            break
        p = p.parent
    for q in reversed(missing):
        q.mkdir(exist_ok=True)


def _shorten(text: str, keep: int = 200) -> str:
    return text if len(text) <= keep else text[: keep // 2] + "…" + text[-keep // 2 :]


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


class _SignalsHeld:
    """Hold SIGINT and SIGTERM for a few system calls (delivered when the block ends), so
    that the output files are replaced all together or not at all."""

    _SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})

    def __enter__(self) -> None:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_BLOCK, self._SIGNALS)

    def __exit__(self, *exc: object) -> None:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, self._SIGNALS)


def write_outputs(
    result: RunResult, out: Path, *, gif: bool = True, staging: Path | None = None
) -> dict[str, Path]:
    """Write ``summary.json``, ``events.jsonl``, ``final.png`` and (``gif``) ``run.gif``.

    The files are written into ``staging`` (a folder inside ``out`` from
    :func:`prepare_output`, made here when not given) and then moved into ``out`` in one
    go, replacing the previous run's files; a previous ``run.gif`` that this run does not
    write is removed. So ``out`` never mixes two runs: when writing fails (a full disk) or
    the process is interrupted, the previous run's files stay as they were. The staging
    folder is removed in every case.

    Raises
    ------
    OSError
        A file could not be written (the previous files are then unchanged).
    """
    from grammps.viz import save_animation, save_figure

    staging = prepare_output(out) if staging is None else staging
    try:
        names = {
            "summary": "summary.json",
            "events": "events.jsonl",
            "figure": "final.png",
        }
        (staging / names["summary"]).write_text(
            json.dumps(result.summary.to_dict(), indent=2) + "\n", encoding="utf-8"
        )
        with (staging / names["events"]).open("w", encoding="utf-8") as fh:
            for e in result.events:
                fh.write(json.dumps(e) + "\n")
        save_figure(result, staging / names["figure"])
        if gif and result.frames:
            save_animation(result, staging / "run.gif")
            names["animation"] = "run.gif"
        written = set(names.values())
        for name in OUTPUT_FILES:
            if (out / name).is_dir() and not (out / name).is_symlink():
                raise IsADirectoryError(errno.EISDIR, "a folder is in the way", str(out / name))
        with _SignalsHeld():
            for name in OUTPUT_FILES:
                if name in written:
                    os.replace(staging / name, out / name)
                elif (out / name).is_file() or (out / name).is_symlink():
                    (out / name).unlink()
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return {key: out / name for key, name in names.items()}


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
        return _list(args.json)
    serve = getattr(args, "serve", None)
    if args.distributed and serve is not None:
        raise InputError(
            "--serve runs the simulation in this process; it does not go with --distributed"
        )
    if not args.distributed and getattr(args, "secure", None) is not None:
        raise InputError("--secure goes with --distributed")
    if not args.distributed and (
        args.topology is not None or (args.time_scale is not None and serve is None)
    ):
        raise InputError(
            "--topology goes with --distributed; --time-scale with --distributed or --serve"
        )
    page_options = [
        o
        for o, v in (
            ("--tls-cert", getattr(args, "tls_cert", None)),
            ("--tls-key", getattr(args, "tls_key", None)),
            ("--token", getattr(args, "token", False) or None),
        )
        if v is not None
    ]
    if page_options and serve is None:
        raise InputError(f"{page_options[0]} goes with --serve")
    page: tuple[Any, str | None] = (None, None)
    if serve is not None:
        from grammps.cli.console_cmd import page_security
        from grammps.console.server import parse_address

        address = parse_address(serve)
        page = page_security(args, address)
        scale = 1.0 if args.time_scale is None else args.time_scale
        if not (math.isfinite(scale) and scale > 0):
            raise InputError(f"--time-scale {args.time_scale:g}: must be a positive number")
    out = Path(args.out) if args.out else Path("grammps-out")
    if args.distributed:
        staging = None if args.no_files else prepare_output(out)
        try:
            return _run_distributed(args, out, staging)
        finally:
            if staging is not None:
                shutil.rmtree(staging, ignore_errors=True)
    path = resolve_scenario(args.scenario or DEFAULT_SCENARIO)
    scenario = SimScenario.load(path)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    if args.fast:
        # a coarser step, but never one the scenario's fastest robot cannot take safely
        longest = min(r.max_step / r.speed for r in scenario.robots)
        scenario = scenario.with_sim(
            dt=max(scenario.sim.dt, min(0.25, longest)),
            plan_time_limit=min(scenario.sim.plan_time_limit, 0.1),
        )
    # The output folder is checked (and a staging folder made in it) before the run, so that
    # a bad --out costs nothing; the staging folder goes away however the run ends.
    staging = None if args.no_files else prepare_output(out)
    try:
        if serve is not None:
            return _run_served(args, scenario, out, staging, address, scale, page)
        return _run(args, scenario, out, staging)
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)


def _run(args: argparse.Namespace, scenario: SimScenario, out: Path, staging: Path | None) -> int:
    err = _StderrConsole()
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} goals"),
        TextColumn("t = {task.fields[sim_time]} s"),
        TimeElapsedColumn(),
        console=err,
        transient=False,
    )
    task = progress.add_task(scenario.name, total=max(1, len(scenario.goals)), sim_time="    0.0")
    sim = Simulation(
        scenario, observers=[_ProgressObserver(progress, task)], record_frames=not args.no_files
    )
    with progress:

        def compiling() -> None:
            progress.update(task, description=f"{scenario.name}: {COMPILING}")

        warm_kernels(compiling)
        progress.update(task, description=scenario.name)
        result = sim.run()
        progress.update(
            task,
            completed=len(result.summary["goals_reached"]),
            total=max(1, len(result.summary["goals_reached"])),
            sim_time=f"{result.sim_time:7.1f}",
        )
    return _report(args, result, out, staging, err)


#: wall seconds the console stays up after the run ends (Ctrl-C ends it sooner)
SERVE_LINGER = 3.0


def _run_served(
    args: argparse.Namespace,
    scenario: SimScenario,
    out: Path,
    staging: Path | None,
    address: tuple[str, int],
    scale: float,
    page: tuple[Any, str | None] = (None, None),
) -> int:
    """``--serve``: the simulation paced at ``scale`` x real time in this thread, the console
    served from others (``docs/console.md``); ``page``: its TLS context and login token."""
    from grammps.console import ConsoleServer, InProcessSource

    err = _StderrConsole()
    sim = Simulation(scenario, record_frames=not args.no_files)
    source = InProcessSource(sim, time_scale=scale)
    # InputError (exit 2) when it cannot listen
    server = ConsoleServer(source, *address, tls=page[0], token=page[1])
    try:
        say = partial(err.print, markup=False, highlight=False, soft_wrap=True)
        warm_kernels(lambda: say(f"{scenario.name}: {COMPILING}"))
        source.prepare()  # the first plan: the page has a whole state from its first look
        server.start()
        # the one place the login token is shown: the address to open
        say(
            f"{scenario.name}: the console is at {server.login_url} (time scale {scale:g}; "
            "Ctrl-C ends)"
        )
        result = source.run()
        outcome = "completed" if result.completed else "not completed"
        say(f"{scenario.name}: the run is over ({outcome}); serving {SERVE_LINGER:g} s more")
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C: stop serving now
            time.sleep(SERVE_LINGER)
    finally:
        server.stop()
    return _report(args, result, out, staging, err)


def _report(
    args: argparse.Namespace,
    result: RunResult,
    out: Path,
    staging: Path | None,
    err: _StderrConsole,
) -> int:
    """Write the files and print the summary; the exit status."""
    write_error: OSError | None = None
    try:
        if staging is not None:
            t0 = time.perf_counter()
            try:
                files = write_outputs(result, out, gif=not args.no_gif, staging=staging)
            except OSError as exc:
                write_error = exc
            else:
                result.timing["rendering"] = time.perf_counter() - t0
                names = ", ".join(p.name for p in files.values())
                err.print(f"wrote {names} to {out.resolve()}")
    finally:  # the summary is printed whatever happened to the files
        if args.json:
            sys.stdout.write(json.dumps(result.summary.to_dict(), indent=2) + "\n")
        else:
            _StdoutConsole().print(_table(result))
    if write_error is not None:
        err.print(
            f"grammps run: cannot write the results to {out} ({_reason(write_error)}): only "
            "the summary is printed; the folder keeps the previous run's files, if any",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
        return 2
    return 0 if result.completed else 1
