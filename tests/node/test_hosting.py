"""Path planners hosted by the placement: the tables a node publishes, and the leader planning
on them instead of its own planners."""

from __future__ import annotations

import math
from typing import Any

import msgpack  # type: ignore[import-untyped]
import numpy as np
import pytest

from grammps.cli.node_cmd import load_scenario
from grammps.intercom.messages import MapUpdate, MissionState, PathCosts
from grammps.intercom.transport import InProcessTransport
from grammps.intercom.wire import WireError, decode, encode
from grammps.node.bus import admissible
from grammps.node.hosting import REPEAT, HostedCosts, PlannerHost
from grammps.node.mission import Leader, MissionContext
from grammps.paths.provider import GridCostProvider
from grammps.sim.loop import robot_speeds, start_map, start_positions


def _ctx(name: str = "five-omni") -> MissionContext:
    return MissionContext.of(load_scenario(name, fast=True))


def _fresh(ctx: MissionContext, grid: Any) -> GridCostProvider:
    return GridCostProvider(
        grid, ctx.goals, start_positions(ctx.scenario), robot_speeds(ctx.scenario)
    )


def _same(a: float | None, b: float) -> bool:
    return (a is None and math.isinf(b)) or (a is not None and a == pytest.approx(b))


def _check_table(ctx: MissionContext, msgs: list[PathCosts], fresh: GridCostProvider) -> None:
    for m in msgs:
        for g, (col, gcol) in m.table().items():
            assert set(col) == set(ctx.order)
            assert all(_same(col[r], fresh.robot_to_goal(r, g)) for r in col)
            assert set(gcol) == set(ctx.goals)
            assert all(_same(gcol[a], fresh.goal_to_goal(a, g)) for a in gcol)


def test_a_host_publishes_the_costs_of_its_goals_and_follows_the_map() -> None:
    ctx = _ctx()
    shared = start_map(ctx.scenario).shared
    name = ctx.order[1]
    host = PlannerHost(ctx, name, shared)
    pos = start_positions(ctx.scenario)
    msgs = host.tick(0.0, None, pos)
    mine = [g for g, r in ctx.placement(None).items() if r == name]
    assert mine and host.goals == mine
    assert [g for m in msgs for g in m.hosted] == mine
    assert all(m.sender == name for m in msgs)
    _check_table(ctx, msgs, _fresh(ctx, shared.grid))
    assert host.tick(0.1, None, pos) == []  # nothing new
    # a wall across the world: the host's planners follow the replica
    rows, cols = shared.shape
    wall = [[r, cols // 2] for r in range(rows // 4, rows)]
    ch = shared.apply(MapUpdate(ctx.order[0], 1.0, cells=wall, obstacle=[True] * len(wall)))
    assert len(ch)
    after = host.tick(1.0, None, pos)
    assert after and after[0].version > msgs[-1].version
    _check_table(ctx, after, _fresh(ctx, shared.grid))
    assert host.tick(1.0 + REPEAT, None, pos)  # repeated for a leader that missed it


def test_a_failed_robots_goals_are_hosted_by_the_survivors() -> None:
    ctx = _ctx()
    shared = start_map(ctx.scenario).shared
    first, second = ctx.order[0], ctx.order[1]
    before = ctx.placement(None)
    st = MissionState(first, 3.0, leader=second, failed=[first], failed_times=[2.0])
    host = PlannerHost(ctx, second, shared)
    msgs = host.tick(3.0, st, start_positions(ctx.scenario))
    moved = [g for g, r in before.items() if r == first and ctx.placement(st)[g] == second]
    kept = [g for g, r in before.items() if r == second]
    assert set(host.goals) == set(moved) | set(kept)
    assert {g for m in msgs for g in m.hosted} == set(host.goals)
    gone = PlannerHost(ctx, first, shared)
    assert gone.tick(3.0, st, {}) == [] and gone.goals == []


def _leader(ctx: MissionContext) -> Leader:
    shared = start_map(ctx.scenario).shared
    lead = Leader(ctx, ctx.order[0], InProcessTransport(), shared, term=1, start=0.0, scale=1.0)
    lead.setup(0.0, arcs={}, poses={}, state=None)
    return lead


def test_the_leader_plans_on_the_hosts_tables() -> None:
    ctx = _ctx()
    lead = _leader(ctx)
    hosted = lead.hosted
    assert isinstance(hosted, HostedCosts)
    goal = ctx.scenario.goal_names[0]
    host = lead.host_of(goal)
    assert host is not None
    other = next(r for r in ctx.order if r != host)
    # the table says nothing reaches the goal: the plan, made on it, cannot reach it
    robots, goals = list(ctx.order), list(ctx.goals)
    dead = PathCosts(
        host,
        1.0,
        version=1,
        robots=robots,
        goals=goals,
        hosted=[goal],
        robot_costs=[[None] * len(robots)],
        goal_costs=[[0.0 if a == goal else None for a in goals]],
    )
    fake = PathCosts(
        other,
        1.0,
        version=1,
        robots=robots,
        hosted=[goal],
        robot_costs=[[1.0] * len(robots)],
        goal_costs=[[]],
    )
    assert lead.take_costs(fake) == 0  # not its host: ignored
    v = hosted.version
    assert lead.take_costs(dead) == 1 and hosted.version > v
    assert hosted.from_table(goal)
    assert math.isinf(hosted.robot_to_goal(other, goal))
    plan = lead.base.replan(1.0, "test")
    assert goal in {u.goal for u in plan.unreachable}
    # its host fails: the goal is priced by the leader's own planner until the new host's
    # table comes
    v = hosted.version
    lead.lost(host, 2.0, replan=False)
    assert hosted.version > v and not hosted.from_table(goal)
    assert math.isfinite(hosted.robot_to_goal(other, goal))
    new = lead.host_of(goal)
    assert new is not None and new != host


def test_tables_are_checked_on_the_wire_and_by_name() -> None:
    ok = PathCosts(
        "R1",
        1.0,
        version=2,
        robots=["R1", "R2"],
        goals=["G1", "G2"],
        hosted=["G1"],
        robot_costs=[[3.0, None]],
        goal_costs=[[0.0, 7.5]],
    )
    assert decode(encode(ok, seq=1)).message == ok
    assert ok.table() == {"G1": ({"R1": 3.0, "R2": None}, {"G1": 0.0, "G2": 7.5})}
    good = msgpack.unpackb(encode(ok, seq=1))
    for bad in (-1.0, float("nan"), float("inf"), True, "3", 1e19, [1.0]):
        with pytest.raises(WireError) as info:
            decode(msgpack.packb(dict(good, robot_costs=[[bad, 1.0]])))
        assert info.value.code == "schema", bad
    for changes in (
        {"robot_costs": [[1.0]]},  # a cost short
        {"goal_costs": []},  # a row short
        {"hosted": ["G1", "G2"]},
        {"robots": ["R 1", "R2"]},
        {"hosted": "G1"},
        {"version": -1},
    ):
        with pytest.raises(WireError) as info:
            decode(msgpack.packb(dict(good, **changes)))
        assert info.value.code == "schema", changes
    # more goals than a wire map may have entries
    many = [f"G{i}" for i in range(300)]
    big = PathCosts(
        "R1", 1.0, goals=many, hosted=many[:2], robot_costs=[[], []], goal_costs=[[1.0] * 300] * 2
    )
    assert decode(encode(big, seq=1)).message == big
    robots, goals = frozenset({"R1", "R2"}), frozenset({"G1", "G2"})
    assert admissible(ok, robots, goals) is None
    for m in (
        PathCosts("R1", 1.0, hosted=["G9"], robot_costs=[[]], goal_costs=[[]]),
        PathCosts("R1", 1.0, robots=["R9"]),
        PathCosts("R1", 1.0, goals=["G9"]),
    ):
        assert admissible(m, robots, goals) is not None


def test_a_cost_table_of_a_large_mission_is_split_under_the_body_limit() -> None:
    ctx = _ctx()
    host = PlannerHost(ctx, ctx.order[0], start_map(ctx.scenario).shared)
    msgs = host.tick(0.0, None, start_positions(ctx.scenario))
    assert all(len(encode(m, seq=1)) < 1 << 20 for m in msgs)
    assert np.all(np.diff([m.version for m in msgs]) > 0)
