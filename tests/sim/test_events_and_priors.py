"""Scheduled events and priors, end to end."""

from __future__ import annotations

from typing import Any

import pytest

from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario

WALL = {"type": "rect", "center": [20, 10], "size": [2, 14]}


def _scenario(**extra: Any) -> SimScenario:
    data: dict[str, Any] = {
        "name": "events",
        "world": {"size": [40, 20]},
        "robots": [
            {"name": "R1", "position": [4, 10], "kind": "omni", "speed": 1.5},
            {"name": "R2", "position": [4, 3], "kind": "omni", "speed": 1.5},
        ],
        "goals": [{"name": "G1", "position": [36, 10]}, {"name": "G2", "position": [36, 16]}],
        "mission": "(R1 | R2)(G1 & G2)",
    }
    data.update(extra)
    return SimScenario.model_validate(data)


def test_an_obstacle_that_appears_is_found_and_driven_around() -> None:
    sc = _scenario(events=[{"type": "obstacle", "at": 2.0, "shape": WALL}])
    res = Simulation(sc, record_frames=False).run()
    assert res.completed
    kinds = [e["event"] for e in res.events]
    assert "obstacle_appeared" in kinds
    appeared = next(e for e in res.events if e["event"] == "obstacle_appeared")
    assert appeared["time"] == 2.0 and appeared["cells"] > 100
    assert res.summary["collisions"] == 0
    assert res.world.discovered[:, 76:84].any()  # the new wall was seen


def test_a_robot_failing_at_a_time_hands_over_its_goals() -> None:
    sc = _scenario(events=[{"type": "fail", "robot": "R1", "at": 3.0}])
    res = Simulation(sc, record_frames=False).run()
    assert res.completed
    assert res.summary["failed_robots"] == ["R1"]
    assert {g["robot"] for g in res.summary["goals_reached"]} == {"R2"}
    fail = next(e for e in res.events if e["event"] == "robot_failed")
    assert fail["robot"] == "R1" and 3.0 <= fail["time"] <= 3.2
    replan = [e for e in res.events if e["event"] == "plan" and e["reason"] == "failure"]
    assert replan and replan[0]["routes"]["R1"] == []


def test_a_known_world_is_planned_around_from_the_start() -> None:
    world = {"size": [40, 20], "obstacles": [WALL]}
    blind = Simulation(_scenario(world=world), record_frames=False)
    blind.setup()
    knowing = Simulation(_scenario(world=world, prior="world"), record_frames=False)
    knowing.setup()
    c_blind = blind.base.costs.robot_to_goal("R1", "G1")
    c_know = knowing.base.costs.robot_to_goal("R1", "G1")
    assert c_blind == pytest.approx(32.0, abs=1.5)  # a straight line
    assert c_know > c_blind + 3.0  # around the wall
    assert knowing.base.shared.raw.any() and not blind.base.shared.raw[1:-1, 1:-1].any()


def test_precedence_makes_a_robot_wait_at_its_goal() -> None:
    sc = SimScenario.model_validate(
        {
            "name": "wait",
            "world": {"size": [40, 20]},
            "robots": [
                {"name": "R1", "position": [3, 10], "kind": "omni", "speed": 1.5},
                {"name": "R2", "position": [30, 5], "kind": "omni", "speed": 1.5},
            ],
            "goals": [{"name": "G1", "position": [36, 15]}, {"name": "G2", "position": [33, 5]}],
            "mission": "R1(G1) -> R2(G2)",
        }
    )
    res = Simulation(sc, record_frames=False).run()
    assert res.completed
    reached = {g["goal"]: g["time"] for g in res.summary["goals_reached"]}
    assert reached["G1"] <= reached["G2"]
    waits = [e for e in res.events if e["event"] == "waiting"]
    assert waits and waits[0]["robot"] == "R2" and waits[0]["time"] < reached["G1"]
