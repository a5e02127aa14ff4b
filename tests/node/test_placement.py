"""The placement of path planners on robots: proportional to compute, stable, deterministic."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from grammps.intercom.messages import MissionState
from grammps.node.mission import MissionContext
from grammps.node.placement import failure_order, hosted, ideal_shares, place
from grammps.sim.scenario import SimScenario

COMPUTE = st.one_of(
    st.integers(1, 8).map(float),
    st.floats(0.01, 1e6, allow_nan=False, allow_infinity=False),
)


@st.composite
def teams(draw: st.DrawFn) -> tuple[list[str], dict[str, float], list[str]]:
    """Goals, robots with their compute (in order), and a failure order (a subset, any order)."""
    m = draw(st.integers(1, 7))
    robots = [f"R{i}" for i in range(m)]
    compute = {r: draw(COMPUTE) for r in robots}
    goals = [f"G{i}" for i in range(draw(st.integers(0, 40)))]
    failed = draw(st.permutations(robots))[: draw(st.integers(0, m))]
    return goals, compute, list(failed)


def _up(compute: dict[str, float], failed: list[str]) -> list[str]:
    return [r for r in compute if r not in failed]


@settings(max_examples=400, deadline=None)
@given(teams())
def test_each_robot_up_holds_within_one_goal_of_its_share(
    team: tuple[list[str], dict[str, float], list[str]],
) -> None:
    goals, compute, failed = team
    for k in range(len(failed) + 1):
        gone = failed[:k]
        up = _up(compute, gone)
        where = place(goals, compute, gone)
        if not up:
            assert where == {}
            continue
        assert set(where) == set(goals) and set(where.values()) <= set(up)
        ideal = ideal_shares(len(goals), compute, up)
        for r in up:
            assert abs(len(hosted(where, r)) - ideal[r]) < 1 + 1e-9, (r, gone, where)


@settings(max_examples=400, deadline=None)
@given(teams())
def test_a_failure_moves_only_the_failed_robots_goals(
    team: tuple[list[str], dict[str, float], list[str]],
) -> None:
    goals, compute, failed = team
    before = place(goals, compute, [])
    for k, f in enumerate(failed):
        after = place(goals, compute, failed[: k + 1])
        if not after:
            break
        for g in goals:
            if before[g] != f:
                assert after[g] == before[g], (g, f)
            else:
                assert after[g] != f
        before = after


@settings(max_examples=200, deadline=None)
@given(teams(), st.randoms(use_true_random=False))
def test_placement_is_a_function_of_the_inputs(
    team: tuple[list[str], dict[str, float], list[str]], rnd: random.Random
) -> None:
    goals, compute, failed = team
    a = place(goals, compute, failed)
    # a fresh copy of every input (as another node builds it), repeats and unknowns ignored
    again = place(list(goals), dict(compute.items()), [*failed, *failed[:1], "nobody"])
    assert a == again
    assert list(a) == [g for g in goals if g in a]


def test_twice_the_compute_gets_twice_the_goals() -> None:
    goals = [f"G{i}" for i in range(9)]
    where = place(goals, {"R1": 1.0, "R2": 2.0})
    assert len(hosted(where, "R1")) == 3 and len(hosted(where, "R2")) == 6
    # R2 fails: its six go to R1, R1's own three stay where they were
    after = place(goals, {"R1": 1.0, "R2": 2.0}, ["R2"])
    assert set(after.values()) == {"R1"}


def test_the_failed_robots_goals_go_by_compute_among_survivors() -> None:
    goals = [f"G{i}" for i in range(12)]
    compute = {"R1": 1.0, "R2": 1.0, "R3": 2.0, "R4": 2.0}
    before = place(goals, compute)
    assert [len(hosted(before, r)) for r in compute] == [2, 2, 4, 4]
    after = place(goals, compute, ["R3"])
    # ideals 3, 3, 6: R3's four go one to R1, one to R2, two to R4
    assert [len(hosted(after, r)) for r in compute] == [3, 3, 0, 6]
    assert all(after[g] == before[g] for g in goals if before[g] != "R3")


def test_every_robot_failed_places_nothing() -> None:
    assert place(["G1"], {"R1": 1.0}, ["R1"]) == {}
    assert place([], {"R1": 1.0}) == {}


def test_every_node_places_from_the_mission_state_in_failure_order(tmp_path: Path) -> None:
    data = {
        "name": "t",
        "world": {"size": [60, 20]},
        "robots": [
            {"name": "R1", "position": [2, 2]},
            {"name": "R2", "position": [12, 2], "compute": 2},
            {"name": "R3", "position": [22, 2], "compute": 0.5},
        ],
        "goals": [{"name": f"G{i}", "position": [5 + 4 * i, 15]} for i in range(12)],
        "mission": "(R1 | R2 | R3)(" + " & ".join(f"G{i}" for i in range(12)) + ")",
    }
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    ctx = MissionContext.of(SimScenario.load(p))
    goals = [f"G{i}" for i in range(12)]
    assert ctx.compute == {"R1": 1.0, "R2": 2.0, "R3": 0.5}
    assert ctx.placement(None) == place(goals, ctx.compute)
    # the state lists the failed in robot order; R3 failed first
    st = MissionState("R1", 9.0, leader="R1", failed=["R2", "R3"], failed_times=[8.0, 3.0])
    assert ctx.placement(st) == place(goals, ctx.compute, ["R3", "R2"])
    assert set(ctx.placement(st).values()) == {"R1"}
    st1 = MissionState("R1", 4.0, leader="R1", failed=["R3"], failed_times=[3.0])
    before, after = ctx.placement(None), ctx.placement(st1)
    assert all(after[g] == before[g] for g in goals if before[g] != "R3")


def test_failure_order_is_by_time_then_listed_order() -> None:
    assert failure_order(["R1", "R2"], [5.0, 5.0]) == ["R1", "R2"]
    assert failure_order(["R1", "R2"], [6.0, 5.0]) == ["R2", "R1"]
    with pytest.raises(ValueError, match="failure times"):
        failure_order(["R1"], [])
