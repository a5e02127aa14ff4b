"""An obstacle that appears on top of a robot traps it: the robot is failed, its visits go to
the others, and a run with nobody left ends at once instead of idling to ``max_time``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from grammps.cli import main

SCENARIO = """\
world: {{size: [30, 20]}}
robots:
{robots}
goals:
  - {{name: G1, position: [{goal}]}}
mission: "{mission}"
events:
  - {{type: obstacle, at: 1, shape: {{type: circle, center: [3, 3], radius: {radius}}}}}
"""


def _run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], goal: str = "25, 15", **fields: str
) -> tuple[int, dict[str, Any]]:
    p = tmp_path / "trap.yaml"
    p.write_text(SCENARIO.format(goal=goal, **fields), encoding="utf-8")
    status = main(["run", str(p), "--no-files", "--fast", "--json"])
    return status, json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("radius", [3, 1.2])
def test_the_only_robot_trapped_ends_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], radius: float
) -> None:
    robots = "  - {name: R1, position: [3, 3], kind: omni}"
    status, s = _run(tmp_path, capsys, robots=robots, mission="R1(G1)", radius=str(radius))
    assert status == 1
    assert s["failed_robots"] == ["R1"]
    assert s["unreachable"] == ["G1"]
    assert s["mission_time"] < 60, "ended when nobody was left, not at max_time"
    assert s["event_counts"].get("robot_trapped") == 1


def test_a_trapped_robot_s_goal_is_taken_over(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robots = (
        "  - {name: R1, position: [3, 3], kind: omni}\n"
        "  - {name: R2, position: [27, 17], kind: omni}"
    )
    # G1 is much nearer R1, which is assigned it first and trapped on the way
    status, s = _run(
        tmp_path, capsys, goal="8, 8", robots=robots, mission="R1(G1) | R2(G1)", radius="2"
    )
    assert status == 0
    assert s["failed_robots"] == ["R1"]
    assert [g["robot"] for g in s["goals_reached"]] == ["R2"]
