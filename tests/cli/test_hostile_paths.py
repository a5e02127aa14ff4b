"""Scenario paths and options the fuzz suite found hostile: FIFOs, long names, NUL bytes,
clutter that cannot fit, ``--fast`` on fast robots."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from grammps.cli import main

TINY = """\
world: {{size: [12, 9]{clutter}}}
robots: [{{name: R1, position: [2, 2], kind: omni, speed: {speed}}}]
goals: [{{name: G1, position: [10, 7]}}]
mission: R1(G1)
"""


def _tiny(tmp_path: Path, *, clutter: str = "", speed: float = 1.0) -> Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(TINY.format(clutter=clutter, speed=speed), encoding="utf-8")
    return p


@pytest.mark.parametrize("command", ["plan", "compile"])
def test_a_fifo_without_writer_is_refused_at_once(tmp_path: Path, command: str) -> None:
    fifo = tmp_path / "scenario.yaml"
    os.mkfifo(fifo)
    proc = subprocess.run(
        [sys.executable, "-m", "grammps", command, "R1(G1)", "--scenario", str(fifo)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "empty" in proc.stderr


@pytest.mark.parametrize(
    "name",
    ["a" * 300, "a" * 300 + ".yaml", "x\0y.yaml", "x\0y", "d/" * 2000 + "s.yaml"],
)
@pytest.mark.parametrize("command", ["run", "plan"])
def test_impossible_scenario_names(
    name: str, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", name, "--no-files"] if command == "run" else ["plan", "--scenario", name]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert len(err) < 1000, "the message quotes a shortened name"


@pytest.mark.parametrize("radius", ["[0.3, 500000]", "[0.3, 3.5]", "[4, 4]", "[0.1, 1e7]"])
def test_clutter_that_cannot_fit_is_bad_input(
    tmp_path: Path, radius: str, capsys: pytest.CaptureFixture[str]
) -> None:
    p = _tiny(tmp_path, clutter=f", clutter: {{count: 3, radius: {radius}}}")
    assert main(["run", str(p), "--no-files"]) == 2
    assert "world.clutter.radius" in capsys.readouterr().err


def test_clutter_region_too_small_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    clutter = ", clutter: {count: 3, radius: [0.5, 1], region: [4, 4, 5, 5]}"
    p = _tiny(tmp_path, clutter=clutter)
    assert main(["run", str(p), "--no-files"]) == 2
    assert "world.clutter.radius" in capsys.readouterr().err


def test_fast_keeps_the_time_step_safe_for_fast_robots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # an omni robot (0.8 m) at 2 m/s may move 0.4 m a step: dt <= 0.2 s, below --fast's 0.25
    p = _tiny(tmp_path, speed=2.0)
    assert main(["run", str(p), "--no-files", "--fast", "--json"]) == 0
    assert '"completed": true' in capsys.readouterr().out


def test_warnings_are_one_line_for_people(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import warnings

    import grammps.cli.plan_cmd as plan_cmd
    from grammps.planner.calibrate import CalibrationCacheWarning

    real = plan_cmd.run

    def warn_then_plan(args: object) -> int:
        warnings.warn(CalibrationCacheWarning("the cache cannot be written"), stacklevel=2)
        return real(args)  # type: ignore[arg-type]

    monkeypatch.setattr(plan_cmd, "run", warn_then_plan)
    status = main(["plan", "--time-limit", "0.2"])
    err = capsys.readouterr().err
    assert status == 0
    assert err.splitlines() == ["grammps plan: warning: the cache cannot be written"]


@pytest.mark.parametrize(
    ("second", "overlaps"),
    [
        ("[2, 2]", True),  # the same place
        ("[2.5, 2.3]", True),  # 0.8 m omni bodies 0.5 m apart
        ("[2.9, 2]", False),  # 0.1 m gap
        ("[2, 2.79]", True),
    ],
)
def test_robots_overlapping_at_the_start_are_bad_input(
    tmp_path: Path, second: str, overlaps: bool, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "two.yaml"
    p.write_text(
        "world: {size: [12, 9]}\n"
        "robots: [{name: R1, position: [2, 2], kind: omni},"
        f" {{name: R2, position: {second}, kind: omni}}]\n"
        "goals: [{name: G1, position: [10, 7]}]\nmission: R1(G1)\n",
        encoding="utf-8",
    )
    status = main(["plan", "--scenario", str(p), "--time-limit", "0.1"])
    err = capsys.readouterr().err
    assert (status == 2) == overlaps, err
    if overlaps:
        assert "robots.1 (R2): its body overlaps robots.0 (R1)'s at the start" in err


def _npy(header: bytes) -> bytes:
    """A .npy file (version 1.0) with this header text, padded as numpy pads it."""
    pad = (-(10 + len(header) + 1)) % 64
    text = header + b" " * pad + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text


@pytest.mark.parametrize(
    "header",
    [
        b"{'descr': '<f8', 'fortran_order': False, 'shape': (3, 3\0), }",  # a NUL
        b"{'descr': '<f8', 'fortran_order': False, 'shape': ((3, 3), }",  # unclosed
        b"{'descr': '<f8', 'fortran_order': False, 'shape': " + b"(" * 400 + b")" * 400 + b"}",
        b"{'descr': '<f8', 'fortran_order': False, 'shape': (3, 3), 'x': 1e999999}",
        b"{'descr': 3, 'fortran_order': False, 'shape': (3, 3), }",
        b"[1, 2, 3]",
        b"'''",
    ],
)
def test_hostile_npy_headers_are_bad_input(
    tmp_path: Path, header: bytes, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "m.npy"
    p.write_bytes(_npy(header) + b"\0" * 72)
    assert main(["path", "--map", str(p), "--from", "0,0", "--to", "1,1"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "m.npy" in err
