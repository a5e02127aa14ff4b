"""Small hand-made run results for the figure tests (no simulation)."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

from grammps.sim.loop import Simulation
from grammps.sim.result import Frame, RobotRecord, RunResult, RunSummary, WorldRecord
from grammps.sim.scenario import SimScenario


def synthetic_result(
    *,
    goals: dict[str, tuple[float, float]] | None = None,
    completed: bool = False,
    states: dict[str, str] | None = None,
    failed: tuple[str, ...] = (),
    events: list[dict[str, Any]] | None = None,
    replans: int = 3,
    reached: tuple[tuple[str, str, float], ...] = (),
    unreachable: tuple[str, ...] = (),
) -> RunResult:
    """A 10 m x 5 m world (0.5 m cells) with two square rocks, one partly seen.

    Rock A covers cells rows 4..7, cols 4..7 (2..4 m, 2..4 m); the robots saw two of its cells.
    Rock B covers rows 2..3, cols 14..15 (7..8 m, 1..2 m) and was never seen. The border
    wall is one cell thick.
    """
    rows, cols, res = 10, 20, 0.5
    truth = np.zeros((rows, cols), dtype=bool)
    truth[0, :] = truth[-1, :] = True
    truth[:, 0] = truth[:, -1] = True
    truth[4:8, 4:8] = True
    truth[2:4, 14:16] = True
    discovered = np.zeros_like(truth)
    discovered[4, 4] = discovered[5, 4] = True
    goals = goals if goals is not None else {"G1": (6.0, 3.5), "G2": (9.0, 4.0)}
    robots = [
        RobotRecord("R1", "car", 0.6, 1.0, 1.5, 120.0),
        RobotRecord("R2", "omni", 0.5, 0.5, 1.0, 360.0),
    ]
    poses = {"R1": (5.5, 1.5, 0.0), "R2": (1.5, 3.5, 1.0)}
    states = states if states is not None else {"R1": "idle", "R2": "idle"}
    summary: dict[str, Any] = {
        "scenario": "synthetic",
        "completed": completed,
        "mission_time": 12.0,
        "goals_reached": [{"goal": g, "robot": r, "time": t} for g, r, t in reached],
        "failed_robots": sorted(failed),
        "unreachable": list(unreachable),
        "replans": replans,
        "sim_time": 12.0,
        "event_counts": {},
    }
    evs = list(events or [])
    for e in evs:
        k = str(e["event"])
        summary["event_counts"][k] = summary["event_counts"].get(k, 0) + 1
    world = WorldRecord(
        truth=truth,
        origin=(0.0, 0.0),
        resolution=res,
        polygons=[
            [(2.0, 2.0), (4.0, 2.0), (4.0, 4.0), (2.0, 4.0)],
            [(7.0, 1.0), (8.0, 1.0), (8.0, 2.0), (7.0, 2.0)],
        ],
        known=np.zeros((rows, cols), dtype=bool),
        discovered=discovered,
        prior=np.zeros((rows, cols), dtype=bool),
        map_resolution=res,
    )
    tracks = {
        "R1": np.array([[0.0, 1.5, 1.5, 0.0], [12.0, 5.5, 1.5, 0.0]]),
        "R2": np.array([[0.0, 1.5, 3.0, 1.0], [12.0, 1.5, 3.5, 1.0]]),
    }
    frame = Frame(
        time=0.0,
        poses={"R1": (1.5, 1.5, 0.0), "R2": (1.5, 3.0, 1.0)},
        states={"R1": "driving", "R2": "driving"},
        routes={"R1": list(goals)[:1], "R2": []},
        known=np.zeros_like(truth),
        reached=frozenset(),
    )
    return RunResult(
        scenario="synthetic",
        description="",
        summary=RunSummary.from_dict(summary),
        events=evs,
        robots=robots,
        goals=goals,
        world=world,
        tracks=tracks,
        routes={"R1": [], "R2": []},
        paths={},
        final_poses=poses,
        states=states,
        frames=[frame],
        sim_time=12.0,
    )


@cache
def tiny_result() -> RunResult:
    """A car and an omni robot, a wall, two goals; the omni robot fails at 6 s."""
    sc = SimScenario.model_validate(
        {
            "name": "tiny",
            "world": {
                "size": [30, 20],
                "obstacles": [{"type": "rect", "center": [15, 10], "size": [2, 10]}],
            },
            "robots": [
                {"name": "R1", "position": [3, 10], "kind": "car", "speed": 2.0},
                {"name": "R2", "position": [3, 3], "kind": "omni", "speed": 1.5},
            ],
            "goals": [{"name": "G1", "position": [26, 10]}, {"name": "G2", "position": [26, 3]}],
            "mission": "(R1 | R2)(G1 & G2)",
            "events": [{"type": "fail", "robot": "R2", "at": 6.0}],
            "sim": {"frame_period": 1.0},
        }
    )
    return Simulation(sc).run()
