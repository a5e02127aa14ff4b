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
