"""``grammps compile`` and ``grammps plan``, in process: output, exit codes, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grammps.cli import main
from grammps.sim.loop import start_costs
from grammps.sim.scenario import SimScenario
from paths.paths_oracle import scipy_field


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


# -- simulation scenarios: planned on the path planners' costs over the known map ------------

SIM_SCENARIO = """
name: walled
world:
  size: [30, 20]
  obstacles:
    - {{type: rect, center: [15, 10], size: [2, 16]}}
{extra_obstacles}
prior: {prior}
robots: [{{name: R1, position: [5, 10], kind: omni, speed: 1.0}}]
goals: [{{name: G1, position: [25, 10]}}]
mission: "R1(G1)"
"""


def _sim_file(tmp_path: Path, prior: str = "world", extra: str = "") -> Path:
    sc = tmp_path / "walled.yaml"
    sc.write_text(SIM_SCENARIO.format(prior=prior, extra_obstacles=extra))
    return sc


def test_plan_on_a_simulation_scenario_goes_around_the_known_wall(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = _sim_file(tmp_path)
    code, out, _ = run(capsys, "plan", "--scenario", str(path), "--json")
    assert code == 0
    cost = json.loads(out)["cost"]
    # the oracle: scipy's Dijkstra on the grid the path planners plan on (speed 1)
    costs = start_costs(SimScenario.load(path))
    field = scipy_field(costs.grid, costs.goal_cell("G1"))
    assert cost == pytest.approx(field[costs.robot_cell("R1")], rel=1e-9)
    assert cost > 20.0 + 5.0  # well above the straight line through the wall


def test_plan_on_a_simulation_scenario_knows_only_the_prior(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Robots that know nothing at the start plan the straight line, as a run's first plan."""
    code, out, _ = run(capsys, "plan", "--scenario", str(_sim_file(tmp_path, "none")), "--json")
    assert code == 0
    assert json.loads(out)["cost"] == pytest.approx(20.0, abs=0.6)


def test_plan_on_a_simulation_scenario_with_a_walled_off_goal(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    box = "\n".join(
        f"    - {{type: rect, center: {c}, size: {s}}}"
        for c, s in [
            ([25, 13], [8, 1]),
            ([25, 7], [8, 1]),
            ([21.5, 10], [1, 7]),
            ([28.5, 10], [1, 7]),
        ]
    )
    path = _sim_file(tmp_path, extra=box)
    code, out, _ = run(capsys, "plan", "--scenario", str(path), "--json")
    assert code == 1
    data = json.loads(out)
    assert data["unreachable"] == ["G1"] and data["cost"] is None
    code, out, _ = run(capsys, "plan", "--scenario", str(path))
    assert code == 1 and "unreachable: G1" in out


def test_plan_on_a_simulation_scenario_refuses_a_goal_inside_an_obstacle(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = _sim_file(tmp_path, extra="    - {type: circle, center: [25, 10], radius: 2}")
    code, out, err = run(capsys, "plan", "--scenario", str(path))
    assert code == 2 and out == ""
    assert "G1" in err and "inside" in err and "Traceback" not in err
