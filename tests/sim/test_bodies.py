"""A robot's body is never terrain: robots do not map each other, idle robots get out of the
way, and only what the map blocks is ever "unreachable"."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from grammps.intercom.messages import Pose
from grammps.intercom.stop_wait import StopAndWait, StopState
from grammps.sim import _kernels as K
from grammps.sim.loop import Simulation
from grammps.sim.robot import RobotState
from grammps.sim.scenario import SimScenario

WALL = {"type": "rect", "center": [15, 7], "size": [2, 14]}


def _run(data: dict[str, Any]) -> tuple[Simulation, dict[str, Any], list[dict[str, Any]]]:
    sim = Simulation(SimScenario.model_validate(data), record_frames=False)
    res = sim.run()
    return sim, res.summary, res.events


def test_the_trade_that_left_a_car_parked_next_to_the_other_cars_goal() -> None:
    """The tester's case: car R2 visits G2, loses G1 to a trade and parks there, next to G3,
    which only R1 may visit; R1's sensor saw R2's body, the shared map took it for an
    obstacle and G3 became "unreachable" (exit 1)."""
    data = {
        "name": "trade-parked",
        "seed": 0,
        "world": {
            "size": [30, 20],
            "obstacles": [{"type": "rect", "center": [13.0, 11.7], "size": [1, 13.8]}],
        },
        "robots": [
            {"name": "R1", "position": [8.8, 8.5], "heading": 90, "kind": "car", "speed": 2.5},
            {"name": "R2", "position": [20.1, 3.3], "heading": 90, "kind": "car", "speed": 2.5},
        ],
        "goals": [
            {"name": "G1", "position": [5.1, 5.4]},
            {"name": "G2", "position": [24.2, 8.5]},
            {"name": "G3", "position": [23.9, 7.7]},
        ],
        "mission": "R1(G3) & (R1 | R2)(G1 & G2)",
        "sim": {"max_time": 300},
    }
    _, s, events = _run(data)
    kinds = [e["event"] for e in events]
    assert "trade" in kinds
    assert "unreachable" not in kinds, [e for e in events if e["event"] == "unreachable"]
    assert s["completed"], s
    assert s["unreachable"] == []
    assert s["collisions"] == 0
    assert {g["goal"] for g in s["goals_reached"]} == {"G1", "G2", "G3"}
    assert {g["robot"] for g in s["goals_reached"] if g["goal"] == "G3"} == {"R1"}


@pytest.mark.parametrize(
    ("kind", "x", "y", "heading"),
    [
        ("car", 25.0, 6.8, 90.0),  # 1.8 m from the goal, its body over it
        ("car", 27.0, 6.0, 180.0),  # next to it
        ("car", 20.0, 10.0, 30.0),  # on the way down to it
        ("omni", 25.0, 5.0, 0.0),  # right on it
    ],
)
def test_an_idle_robot_on_or_next_to_a_goal_gets_out_of_the_way(
    kind: str, x: float, y: float, heading: float
) -> None:
    data = {
        "name": "parked",
        "seed": 0,
        "world": {"size": [30, 20], "obstacles": [WALL]},
        "robots": [
            {"name": "R1", "position": [4, 4], "heading": 0, "kind": "car", "speed": 2.5},
            {"name": "R2", "position": [x, y], "heading": heading, "kind": kind, "speed": 1.5},
        ],
        "goals": [{"name": "G1", "position": [25, 5]}],
        "mission": "R1(G1)",
        "sim": {"max_time": 300},
    }
    _, s, events = _run(data)
    kinds = [e["event"] for e in events]
    assert "unreachable" not in kinds
    assert s["completed"], s
    assert s["collisions"] == 0
    moves = [e for e in events if e["event"] == "give_way"]
    assert moves and all(e["robot"] == "R2" and e["for"] == ["R1"] for e in moves)
    assert s["distance"]["R2"] > 1.0


def test_a_robot_in_view_is_not_mapped_as_an_obstacle() -> None:
    """R2 stands 3 m in front of R1's sensor: R1 sees it (the ray stops there) but neither
    its own map nor the shared map holds an obstacle under R2."""
    data = {
        "name": "in-view",
        "world": {"size": [20, 10]},
        "robots": [
            {"name": "R1", "position": [4, 5], "heading": 0, "kind": "omni", "speed": 1.0},
            {"name": "R2", "position": [7, 5], "heading": 90, "kind": "omni", "speed": 1.0},
        ],
        "goals": [{"name": "G1", "position": [4, 8]}],
        "mission": "R2(G1)",
    }
    sim = Simulation(SimScenario.model_validate(data), record_frames=False)
    sim.setup()
    r1 = sim.robots[0]
    hidden = sim.world.cell(9.0, 5.0)  # behind R2, seen from R1
    for _ in range(3):
        sim.tick()
    under = sim.world.cell(7.0, 5.0)
    assert r1.local[under] != K.OBSTACLE
    assert r1.local[hidden] == K.UNKNOWN or sim.robots[1].state is not RobotState.IDLE
    shared = sim.base.shared
    cr, cc = (int(v) for v in np.floor((np.array([5.0, 7.0]) - 0.0) / shared.resolution))
    assert not shared.raw[cr - 1 : cr + 2, cc - 1 : cc + 2].any()
    assert math.isfinite(sim.base.costs.robot_to_goal("R1", "G1"))


def test_a_broken_down_robot_is_an_obstacle() -> None:
    """A failed robot will not move again: the others map it like any obstacle."""
    data = {
        "name": "wreck",
        "world": {"size": [20, 10]},
        "robots": [
            {"name": "R1", "position": [4, 5], "heading": 0, "kind": "omni", "speed": 1.0},
            {"name": "R2", "position": [7, 5], "heading": 90, "kind": "omni", "speed": 1.0},
        ],
        "goals": [{"name": "G1", "position": [15, 5]}],
        "mission": "R1(G1)",
        "events": [{"type": "fail", "robot": "R2", "at": 0.1}],
    }
    sim = Simulation(SimScenario.model_validate(data), record_frames=False)
    sim.setup()
    for _ in range(4):
        sim.tick()
    assert "R2" in sim.robots[0].failed_others
    (r0, c0), (r1, c1) = sim.world.cell(6.5, 4.5), sim.world.cell(7.5, 5.5)
    assert (sim.robots[0].local[r0 : r1 + 1, c0 : c1 + 1] == K.OBSTACLE).any()


# -- stop-and-wait for a robot out of the others' way -----------------------------------------


def _pose(name: str, x: float, t: float, prio: int, moving: bool = True) -> Pose:
    return Pose(name, t, x=x, y=0.0, moving=moving, priority=prio, radius=1.0)


def test_a_yielding_robot_stops_only_when_about_to_meet() -> None:
    sw = StopAndWait("R2", 1, stop_distance=10.0)
    assert sw.update(_pose("R2", 0, 0, 1), {"R1": _pose("R1", 6, 0, 0)}).state is StopState.STOPPED
    sw = StopAndWait("R2", 1, stop_distance=10.0, yield_gap=1.5)
    me, far, near = _pose("R2", 0, 0, 1), _pose("R1", 6, 0, 0), _pose("R1", 3, 0, 0)
    assert sw.update(me, {"R1": far}, yielding=True).state is StopState.GO
    assert sw.update(me, {"R1": near}, yielding=True).state is StopState.STOPPED


def test_a_robot_stopped_too_long_goes_on() -> None:
    sw = StopAndWait("R2", 1, stop_distance=10.0, patience=3.0)
    other = {"R1": _pose("R1", 5, 0, 0)}
    states = [sw.update(_pose("R2", 0, t / 2, 1), other).state for t in range(12)]
    assert states[0] is StopState.STOPPED
    assert StopState.GO in states[6:9]  # after 3 s
    assert states.count(StopState.GO) >= 5


def test_the_votes_lead_around_a_robot_standing_in_the_way() -> None:
    """The path planner's advice plans around a robot that stands still (a temporary
    obstacle for the votes only: the costs of the mission planner do not change)."""
    data = {
        "name": "around",
        "world": {"size": [20, 10]},
        "robots": [
            {"name": "R1", "position": [4, 5], "heading": 0, "kind": "omni", "speed": 1.0},
            {"name": "R2", "position": [7, 5], "heading": 90, "kind": "omni", "speed": 1.0},
        ],
        "goals": [{"name": "G1", "position": [15, 5]}],
        "mission": "R1(G1)",
    }
    sim = Simulation(SimScenario.model_validate(data), record_frames=False)
    sim.setup()
    base = sim.base
    arcs = base.arcs["R1"]
    votes = base.votes("R1", "G1", (4.0, 5.0, 0.0))
    n = len(sim.robots[0].navigator.arcs)  # the driven arcs (their cuts follow)
    heading = np.degrees(arcs[:n, 0])
    ahead = int(np.argmin(np.abs(heading)))
    best = int(np.nanargmax(votes[:n]))
    assert votes[ahead] < votes[best]
    assert 10 <= abs(heading[best]) <= 60  # past R2, not into it
    assert base.costs.robot_to_goal("R1", "G1") == pytest.approx(11.0, abs=0.6)
