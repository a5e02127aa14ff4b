"""``grammps run``: in-process, exit codes, files, JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from grammps.cli import main
from grammps.cli.run_cmd import DEFAULT_SCENARIO
from grammps.sim.scenario import shipped_scenarios


def test_run_a_shipped_scenario_writes_everything(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["run", "takeover", "--out", str(out), "--seed", "3"]) == 0
    for name in ("final.png", "run.gif", "events.jsonl", "summary.json"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True and summary["failed_robots"] == ["R1"]
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert {"plan", "goal_reached", "robot_failed", "takeover"} <= {e["event"] for e in events}
    captured = capsys.readouterr()
    assert "takeover" in captured.out and "R2" in captured.out  # the summary table
    assert "wrote" in captured.err


def test_json_and_exit_1_when_not_completed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = main(["run", "walled-goal", "--json", "--no-files", "--fast"])
    assert status == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["completed"] is False and summary["unreachable"] == ["G3"]


def test_default_scenario_and_default_output_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert DEFAULT_SCENARIO in shipped_scenarios()
    monkeypatch.chdir(tmp_path)
    sc = yaml.safe_load(shipped_scenarios()["one-car"].read_text())
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(sc))
    assert main(["run", "mine.yaml", "--no-gif"]) == 0
    assert (tmp_path / "grammps-out" / "final.png").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "no-such-scenario"], "shipped"),
        (["run", "missing.yaml"], "no scenario file"),
    ],
)
def test_bad_input_exits_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_invalid_scenario_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(
        "name: bad\nworld: {size: [10, 10]}\nrobots: [{name: R1, position: [1, 1], kind: tank}]\n"
        "mission: R1(G1)\n"
    )
    assert main(["run", str(p)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "robots.0.kind" in err and "Traceback" not in err


def test_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--list"]) == 0
    out = capsys.readouterr().out
    for name in shipped_scenarios():
        assert name in out
