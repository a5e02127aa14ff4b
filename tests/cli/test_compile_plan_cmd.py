"""``grammps compile`` and ``grammps plan``, in process: output, exit codes, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grammps.cli import main


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_compile_example_from_the_issue(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "compile", "((R1 & R2) | R3)(G1 -> (G2 | G3))")
    assert code == 0
    lines = out.splitlines()
    assert lines[1] == "form: c0 & c1 | c2"  # each robot's sequence with its choice: a gtsp
    assert [ln.split()[1] for ln in lines[2:]] == ["gtsp"] * 3
    assert lines[4].split(None, 2)[2] == "R3(G1 -> (G2 | G3))"


def test_compile_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "compile", "--json", "(R1 | R2)(G1 & G2)")
    assert code == 0
    data = json.loads(out)
    assert data["tree"] == {"op": "component", "id": 0}
    assert data["components"][0]["kind"] == "mtsp"


def test_compile_default_is_the_slide_example(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "compile")
    assert code == 0 and "mtsp" in out


@pytest.mark.parametrize(
    "mission",
    ["", "R1(", "R1()", "R1(G1) ->", "(R1 -> R2)(G1)", "R1(G1) & G2", "R1(R2(G1))", "R1 G1", "%"],
)
def test_bad_missions_exit_2_with_one_message(
    capsys: pytest.CaptureFixture[str], mission: str
) -> None:
    code, out, err = run(capsys, "compile", mission)
    assert code == 2
    assert out == ""
    assert err.startswith("grammps compile: ") and "Traceback" not in err


def test_unknown_names_against_a_scenario(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    sc = tmp_path / "s.yaml"
    sc.write_text("robots: [{name: R1, position: [0, 0]}]\ngoals: [{name: G1, position: [1, 1]}]\n")
    code, _, err = run(capsys, "compile", "--scenario", str(sc), "R1(G7)")
    assert code == 2 and "G7" in err


def test_plan_default_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "plan", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["optimal"] is True
    assert set(data["routes"]) == {"R1", "R2"}
    assert all(rt[-1] == "G5" for rt in data["routes"].values())
    assert data["metric"] == "minmax"


def test_plan_with_tables_and_unreachable(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    sc = tmp_path / "s.yaml"
    sc.write_text(
        """
robots: [{name: R1, position: [0, 0]}, {name: R2, position: [0, 0], speed: 2}]
goals: [{name: G1, position: [0, 0]}, {name: G2, position: [0, 0]}]
mission: "(R1 | R2)(G1 & G2)"
costs:
  robot_to_goal: {R1: {G1: 12.5, G2: null}, R2: {G1: 4}}
  goal_to_goal: {G1: {G2: null}}
"""
    )
    code, out, _ = run(capsys, "plan", "--scenario", str(sc), "--json")
    assert code == 1
    data = json.loads(out)
    assert data["cost"] is None and data["unreachable"] == ["G2"]
    assert data["routes"] == {"R1": [], "R2": ["G1"]}
    assert data["times"]["R2"] == [2.0]


def test_plan_metric_sum(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, _ = run(capsys, "plan", "--metric", "sum", "--json")
    assert code == 0 and json.loads(out)["metric"] == "sum"


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("robots: [{name: R1, position: [0, 0], speed: -1}]", "robots.0.speed"),
        ("robots: [{name: R1, position: [0]}]", "robots.0.position"),
        ("robots: []", "robots"),
        ("robots: [{name: R1, position: [0, 0]}\n", "not valid YAML"),
        ("- 1\n- 2\n", "mapping"),
        ("robots: [{name: 1R, position: [0, 0]}]", "not a name"),
        ("robots: [{name: R1, position: [0, 0]}, {name: R1, position: [1, 0]}]", "two robots"),
        ("robots: [{name: R1, position: [0, 0]}]\nmetric: fastest", "unknown metric"),
    ],
)
def test_broken_scenarios_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, content: str, needle: str
) -> None:
    sc = tmp_path / "bad.yaml"
    sc.write_text(content)
    code, _, err = run(capsys, "plan", "R1(G1)", "--scenario", str(sc))
    assert code == 2
    assert needle in err and "Traceback" not in err
    assert str(sc) in err


def test_missing_scenario_file(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "plan", "--scenario", "/nonexistent/x.yaml")
    assert code == 2 and "cannot read scenario file" in err


def test_bad_metric_and_time_limit(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, "plan", "--metric", "weighted:1")[0] == 2
    assert run(capsys, "plan", "--time-limit", "-1")[0] == 2
    code, out, _ = run(capsys, "plan", "--metric", "weighted:1,0.5", "--json")
    assert code == 0 and json.loads(out)["metric"] == "weighted:1,0.5"


def test_unknown_command_and_flags_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["frobnicate"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["plan", "--no-such-flag"])
    assert e.value.code == 2
