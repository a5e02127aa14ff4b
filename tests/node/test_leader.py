"""The leader in one process (no network): resuming from a mission state, and that it drives
the base station through its public methods only."""

from __future__ import annotations

import ast
from pathlib import Path

from grammps.cli.node_cmd import load_scenario
from grammps.intercom.transport import InProcessTransport
from grammps.node.mission import Leader, MissionContext
from grammps.sim.loop import start_map

MISSION_PY = Path(__file__).parents[2] / "src" / "grammps" / "node" / "mission.py"


def _leader(ctx: MissionContext, name: str, term: int) -> Leader:
    shared = start_map(ctx.scenario).shared
    return Leader(ctx, name, InProcessTransport(), shared, term=term, start=0.0, scale=1.0)


def test_a_resumed_leader_keeps_every_visit_and_failure_once() -> None:
    ctx = MissionContext.of(load_scenario("two-cars", fast=True))
    first = _leader(ctx, "R1", 1)
    first.setup(0.0, arcs={}, poses={}, state=None)
    st0 = first.current(0.0)
    g = st0.assigned["R1"]
    assert g is not None
    assert first.arrival("R1", g, 5.0) is True
    assert first.arrival("R1", g, 5.0) is False  # a repeat is taken in once
    first.lost("R2", 6.0)
    st = first.state(6.0)
    assert st is not None and st.failed == ["R2"]
    assert [v[:2] for v in st.visits] == [["R1", g]]

    second = _leader(ctx, "R1", 2)
    second.setup(7.0, arcs={}, poses={}, state=st)
    resumed = second.current(7.0)
    assert resumed.visits == st.visits
    assert resumed.failed == ["R2"] and resumed.failed_times == [6.0]
    assert second.arrival("R1", g, 5.0) is False  # acked before the change of leader
    assert second.base.planner is not None
    # the visit is done in the new mission planner too: R2's goals all went to R1
    left = [x for rt in resumed.plan.values() for x in rt]
    assert g not in left and resumed.plan["R2"] == []


def test_the_leader_uses_no_private_member_of_the_base_station() -> None:
    tree = ast.parse(MISSION_PY.read_text())
    private = [
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute)
        and n.attr.startswith("_")
        and not n.attr.startswith("__")
        and isinstance(n.value, ast.Attribute | ast.Name)
        and (n.value.attr if isinstance(n.value, ast.Attribute) else n.value.id) == "base"
    ]
    assert private == []


def test_a_leader_applies_a_scheduled_amendment_and_its_successor_resumes_it() -> None:
    """The scenario's amendment is applied by the leader at its time and carried by the
    mission state; a new leader resumes the amended mission (visits before it as the record,
    the new goal's position, no amendment applied twice)."""
    ctx = MissionContext.of(load_scenario("walled-amendment", fast=True))
    (a,) = ctx.scenario.amendments
    first = _leader(ctx, "R1", 1)
    first.setup(0.0, arcs={}, poses={}, state=None)
    g = first.current(0.0).assigned["R1"]
    assert g is not None
    first.arrival("R1", g, 5.0)
    first.amend_tick(a.time - 1.0)
    assert first.scheduled == 0
    first.amend_tick(a.time)
    st = first.state(a.time)
    assert st is not None
    assert st.mission == a.mission and st.scheduled == 1 and st.mission_from == 1
    assert set(st.added_goals) == {x.name for x in a.goals}
    amended = [e for e in first.drain_events() if e["event"] == "amended"]
    assert len(amended) == 1
    want_left = first.base.planner.remaining_mission()  # type: ignore[union-attr]

    second = _leader(ctx, "R2", 2)
    second.setup(a.time + 1.0, arcs={}, poses={}, state=st)
    resumed = second.current(a.time + 1.0)
    assert resumed.mission == a.mission and resumed.added_goals == st.added_goals
    assert resumed.visits == st.visits and resumed.scheduled == 1
    assert second.base.planner is not None
    assert second.base.planner.remaining_mission() == want_left
    second.amend_tick(a.time + 2.0)  # already applied: not again
    assert not [e for e in second.drain_events() if e["event"] == "amended"]
    routes = [x for rt in resumed.plan.values() for x in rt]
    assert set(routes) <= {x.name for x in a.goals} | set(ctx.goals)
    assert all(x not in routes for x in ("G1", "G2", "G3", "G4") if x != g)  # dropped
