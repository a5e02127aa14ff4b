"""``grammps run``'s output folder: checked before the run, replaced as a whole, never lost.

Most tests stand a recorded result in for the simulation (``_FakeSimulation``): what is
tested is the writing, not the run. One test runs a tiny scenario for real.
"""

from __future__ import annotations

import errno
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import grammps.cli.run_cmd as run_cmd
from grammps.cli import main
from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario

TINY = """\
name: tiny
world: {size: [10, 8]}
robots:
  - {name: R1, position: [2, 2], kind: omni, speed: 1.0}
goals:
  - {name: G1, position: [6, 5]}
mission: "R1(G1)"
"""

#: what ``grammps run`` writes
FILES = ("events.jsonl", "final.png", "run.gif", "summary.json")


@pytest.fixture(scope="module")
def tiny_yaml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("scenario") / "tiny.yaml"
    p.write_text(TINY, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def recorded(tiny_yaml: Path) -> RunResult:
    """A real run of the tiny scenario, frames recorded."""
    sc = SimScenario.load(tiny_yaml)
    sc = sc.with_sim(plan_time_limit=min(sc.sim.plan_time_limit, 0.1))
    return Simulation(sc, record_frames=True).run()


class _FakeSimulation:
    """Stands in for :class:`Simulation`: returns ``result``, or raises ``error``."""

    result: RunResult | None = None
    error: BaseException | None = None
    constructed = 0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        type(self).constructed += 1

    def run(self) -> RunResult:
        if self.error is not None:
            raise self.error
        assert self.result is not None
        return self.result


@pytest.fixture
def fake(recorded: RunResult, monkeypatch: pytest.MonkeyPatch) -> Iterator[type[_FakeSimulation]]:
    class Fake(_FakeSimulation):
        pass

    Fake.result = recorded
    monkeypatch.setattr(run_cmd, "Simulation", Fake)
    yield Fake


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _no_staging_left(folder: Path) -> bool:
    return not any(p.name.startswith(".grammps-run-") for p in folder.iterdir())


def _previous_run(out: Path) -> dict[str, bytes]:
    out.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        (out / name).write_bytes(f"previous {name}\n".encode())
    (out / "notes.txt").write_text("the user's own file\n")
    return _snapshot(out)


# ---------------------------------------------------------------- checked before the run


def _bad_outs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    blocked = tmp_path / "blocked"
    (blocked / "final.png").mkdir(parents=True)
    outs = {
        "existing file": (a_file, "is not a folder"),
        "/dev/null": (Path("/dev/null"), "is not a folder"),
        "below a file": (a_file / "sub", "cannot create"),
        "below /dev/null": (Path("/dev/null/sub/dir"), "cannot create"),
        "a folder in the way": (blocked, "final.png is a folder"),
    }
    if Path("/proc/self").is_dir():
        outs["unwritable folder (/proc)"] = (Path("/proc/self"), "cannot write")
    return outs


@pytest.mark.parametrize(
    "case",
    [
        "existing file",
        "/dev/null",
        "below a file",
        "below /dev/null",
        "a folder in the way",
        "unwritable folder (/proc)",
    ],
)
def test_bad_out_exits_2_before_the_run(
    case: str,
    tiny_yaml: Path,
    fake: type[_FakeSimulation],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    outs = _bad_outs(tmp_path)
    if case not in outs:
        pytest.skip("no /proc here")
    out, needle = outs[case]
    assert main(["run", str(tiny_yaml), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fake.constructed == 0, "the run started although --out is unusable"
    assert f"--out {out}" in err and needle in err and "Traceback" not in err


@pytest.mark.skipif(
    sys.platform == "win32" or os.geteuid() == 0, reason="root writes into read-only folders"
)
def test_read_only_folder_exits_2_before_the_run(
    tiny_yaml: Path, fake: type[_FakeSimulation], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["run", str(tiny_yaml), "--out", str(ro)]) == 2
    finally:
        ro.chmod(0o700)
    assert fake.constructed == 0
    assert "cannot write" in capsys.readouterr().err


def test_no_files_ignores_out(
    tiny_yaml: Path, fake: type[_FakeSimulation], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", str(tiny_yaml), "--out", "/dev/null", "--no-files", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["completed"] is True


def test_missing_folders_are_created(
    tiny_yaml: Path, fake: type[_FakeSimulation], tmp_path: Path
) -> None:
    out = tmp_path / "a" / "b" / "c"
    assert main(["run", str(tiny_yaml), "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == set(FILES)


# ---------------------------------------------------------------- one run's files, whole


def test_a_run_replaces_the_whole_previous_set(
    tiny_yaml: Path, fake: type[_FakeSimulation], recorded: RunResult, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    before = _previous_run(out)
    assert main(["run", str(tiny_yaml), "--out", str(out)]) == 0
    after = _snapshot(out)
    assert set(after) == set(before)
    for name in FILES:
        assert after[name] != before[name], name
    assert after["notes.txt"] == before["notes.txt"]  # not ours: left alone
    assert json.loads(after["summary.json"]) == recorded.summary
    assert _no_staging_left(out)


def test_no_gif_removes_the_previous_gif(
    tiny_yaml: Path, fake: type[_FakeSimulation], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    _previous_run(out)
    assert main(["run", str(tiny_yaml), "--out", str(out), "--no-gif"]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"events.jsonl", "final.png", "summary.json", "notes.txt"}


@pytest.mark.parametrize("where", ["run", "figure", "animation"])
def test_an_interrupted_run_leaves_the_previous_set(
    where: str,
    tiny_yaml: Path,
    fake: type[_FakeSimulation],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "out"
    before = _previous_run(out)

    def interrupt(*args: Any, **kwargs: Any) -> Path:
        path = Path(args[1])
        path.write_bytes(b"half a file")  # a partial write, then Ctrl-C
        raise KeyboardInterrupt

    if where == "run":
        fake.error = KeyboardInterrupt()
    else:
        import grammps.viz

        name = "save_figure" if where == "figure" else "save_animation"
        monkeypatch.setattr(grammps.viz, name, interrupt)
    assert main(["run", str(tiny_yaml), "--out", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _snapshot(out) == before
    assert _no_staging_left(out)


@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_disk_full_while_writing_keeps_the_summary(
    json_flag: list[str],
    tiny_yaml: Path,
    fake: type[_FakeSimulation],
    recorded: RunResult,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "out"
    before = _previous_run(out)

    def full(*args: Any, **kwargs: Any) -> Path:
        Path(args[1]).write_bytes(b"\x89PNG half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    import grammps.viz

    monkeypatch.setattr(grammps.viz, "save_figure", full)
    assert main(["run", str(tiny_yaml), "--out", str(out), *json_flag]) == 2
    captured = capsys.readouterr()
    if json_flag:
        assert json.loads(captured.out) == recorded.summary
    else:
        assert "tiny" in captured.out and "completed" in captured.out
    assert "cannot write the results" in captured.err
    assert os.strerror(errno.ENOSPC) in captured.err and "Traceback" not in captured.err
    assert _snapshot(out) == before
    assert _no_staging_left(out)


def test_write_outputs_on_its_own(recorded: RunResult, tmp_path: Path) -> None:
    files = run_cmd.write_outputs(recorded, tmp_path, gif=False)
    assert set(files) == {"summary", "events", "figure"}
    assert all(p.parent == tmp_path and p.stat().st_size > 0 for p in files.values())
    assert _no_staging_left(tmp_path)


def test_a_real_run_in_a_used_folder(
    tiny_yaml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """End to end, no stand-in: the tiny scenario, into a folder holding an older run."""
    out = tmp_path / "out"
    before = _previous_run(out)
    assert main(["run", str(tiny_yaml), "--out", str(out), "--no-gif", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    after = _snapshot(out)
    assert set(after) == set(before) - {"run.gif"}
    assert json.loads(after["summary.json"]) == summary
    assert after["final.png"].startswith(b"\x89PNG")
    assert _no_staging_left(out)


# ------------------------------------------------------------------ standard output itself


def _den() -> list[str]:
    from data_dir import DATA_DIR

    den = DATA_DIR / "movingai" / "den520d.map"
    return ["path", "--map", str(den), "--scen", f"{den}.scen", "--limit", "30"]


def _commands(tiny: Path) -> dict[str, list[str]]:
    return {
        "compile": ["compile"],
        "compile --json": ["compile", "--json"],
        "plan": ["plan", "--time-limit", "0.2"],
        "plan --json": ["plan", "--json", "--time-limit", "0.2"],
        "path --scen": _den(),
        "run --list": ["run", "--list"],
        "run": ["run", str(tiny), "--no-files", "--fast"],
        "--help": ["--help"],
        "compile --help": ["compile", "--help"],
        "--version": ["--version"],
    }


#: one command of each kind of output (compile --json and plan share the code of the others)
COMMAND_NAMES = [
    "compile",
    "plan --json",
    "path --scen",
    "run --list",
    "run",
    "--help",
    "--version",
]


def _grammps(args: list[str], stdout: Any, cwd: Path) -> tuple[int, str]:
    """Run ``python -m grammps ARGS`` with the given stdout; (status, stderr)."""
    import subprocess

    proc = subprocess.run(
        [sys.executable, "-m", "grammps", *args],
        stdout=stdout,
        stderr=subprocess.PIPE,
        cwd=cwd,
        timeout=120,
        check=False,
    )
    return proc.returncode, proc.stderr.decode("utf-8", "replace")


@pytest.mark.parametrize("name", COMMAND_NAMES)
def test_closed_pipe_on_stdout(name: str, tiny_yaml: Path, tmp_path: Path) -> None:
    """A reader that has gone (``| head -c 0``): status 2, nothing on stderr, no traceback."""
    r, w = os.pipe()
    os.close(r)  # every write to w now fails with EPIPE
    try:
        status, err = _grammps(_commands(tiny_yaml)[name], w, tmp_path)
    finally:
        os.close(w)
    assert status == 2, err
    assert "Traceback" not in err and "Exception ignored" not in err
    assert "Broken pipe" not in err and "BrokenPipeError" not in err


@pytest.mark.parametrize("name", COMMAND_NAMES)
def test_full_disk_on_stdout(name: str, tiny_yaml: Path, tmp_path: Path) -> None:
    """``> /dev/full``: status 2 and one line saying why."""
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here")
    with open("/dev/full", "wb") as full:
        status, err = _grammps(_commands(tiny_yaml)[name], full, tmp_path)
    assert status == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip() and "━" not in ln]
    assert lines[-1] == "grammps: cannot write the output: No space left on device", err
    assert "Traceback" not in err and "Exception ignored" not in err


def test_head_in_a_real_shell_pipeline(tmp_path: Path) -> None:
    """``grammps compile @big | head -c 1`` in a shell: the output is larger than the pipe."""
    import shlex
    import subprocess

    big = tmp_path / "big.mission"
    big.write_text(" & ".join(f"R1(G{i})" for i in range(30000)))  # output >> a pipe's 64 KiB
    cmd = f"{shlex.quote(sys.executable)} -m grammps compile @{shlex.quote(str(big))} | head -c 1"
    proc = subprocess.run(
        ["bash", "-c", f"set -o pipefail; {cmd} >/dev/null"],
        capture_output=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr == b""


def test_closed_stderr_does_not_stop_a_run(tiny_yaml: Path, tmp_path: Path) -> None:
    """The progress bar writes to stderr; with stderr gone the run still writes its files."""
    import subprocess

    r, w = os.pipe()
    os.close(r)
    out = tmp_path / "out"
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "grammps", "run", str(tiny_yaml), "--fast", "--out", str(out)],
            stdout=subprocess.DEVNULL,
            stderr=w,
            timeout=120,
            check=False,
        )
    finally:
        os.close(w)
    assert proc.returncode == 0
    assert {p.name for p in out.iterdir()} == set(FILES)


def test_exit_statuses_are_documented(capsys: pytest.CaptureFixture[str]) -> None:
    from grammps.cli import EXIT_STATUS

    with pytest.raises(SystemExit):
        main(["--help"])
    shown = " ".join(capsys.readouterr().out.split())
    for code, meaning in EXIT_STATUS.items():
        assert f"{code} {' '.join(meaning.split())}" in shown
    readme = Path(__file__).resolve().parents[2] / "README.md"
    text = " ".join(readme.read_text(encoding="utf-8").split())
    assert "2 bad input" in text and "an output that cannot be written" in text


def test_list_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    from grammps.sim.scenario import shipped_scenarios

    assert main(["run", "--list", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert set(listing) == set(shipped_scenarios())
    assert all(Path(v["path"]).is_file() and v["description"] for v in listing.values())


def test_full_stderr_does_not_stop_a_run(tiny_yaml: Path, tmp_path: Path) -> None:
    """``2> /dev/full``: the progress bar is lost, the run and its files are not."""
    import subprocess

    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here")
    out = tmp_path / "out"
    with open("/dev/full", "wb") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "grammps", "run", str(tiny_yaml), "--fast", "--out", str(out)],
            stdout=subprocess.DEVNULL,
            stderr=full,
            timeout=120,
            check=False,
        )
    assert proc.returncode == 0
    assert {p.name for p in out.iterdir()} == set(FILES)


def test_nul_in_out(
    tiny_yaml: Path, fake: type[_FakeSimulation], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", str(tiny_yaml), "--out", "a\0b"]) == 2
    assert fake.constructed == 0 and "NUL" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["deep", "long name"])
def test_hostile_out_names(
    kind: str,
    tiny_yaml: Path,
    fake: type[_FakeSimulation],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Thousands of levels (mkdir -p recursed once a level) or a name the system refuses:
    refused, and nothing created."""
    out = tmp_path / "/".join(["d"] * 3000) if kind == "deep" else tmp_path / ("x" * 400)
    status = main(["run", str(tiny_yaml), "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and "--out" in err and "Traceback" not in err, err
    assert fake.constructed == 0
    assert not any(tmp_path.iterdir()) or {p.name for p in tmp_path.iterdir()} == {"scenario"}


def test_a_few_new_folders_are_fine_many_are_refused(
    tiny_yaml: Path,
    fake: type[_FakeSimulation],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    ok = tmp_path / "/".join(["d"] * run_cmd.MAX_NEW_FOLDERS)
    assert main(["run", str(tiny_yaml), "--out", str(ok), "--no-gif"]) == 0
    deep = tmp_path / "e" / "/".join(["d"] * run_cmd.MAX_NEW_FOLDERS)
    assert main(["run", str(tiny_yaml), "--out", str(deep)]) == 2
    assert "create the parent folder first" in capsys.readouterr().err
    assert not (tmp_path / "e").exists()
