"""Simulation.setup: one step per responsibility, each its own method."""

from __future__ import annotations

import inspect

from grammps.planner import PlannerParams
from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario

STEPS = (
    "_build_world",
    "_priority_order",
    "_build_robots",
    "_schedule_events",
    "_build_base",
    "_connect",
    "_start_clocks",
)


def test_setup_is_a_short_sequence_of_named_steps() -> None:
    src = inspect.getsource(Simulation.setup)
    assert len(src.splitlines()) <= 20
    for step in STEPS:
        assert f"self.{step}(" in src
        method = getattr(Simulation, step)
        assert len(inspect.getsource(method).splitlines()) <= 45, step


def test_a_step_can_be_replaced_in_a_subclass() -> None:
    class Capped(Simulation):
        def planner_params(self) -> PlannerParams:
            return PlannerParams(time_limit=0.5, seed=7)

    sc = SimScenario.from_data(
        {
            "world": {"size": [12, 8]},
            "robots": [{"name": "R1", "position": [2, 4], "kind": "omni"}],
            "goals": [{"name": "G1", "position": [10, 4]}],
            "mission": "R1(G1)",
        },
        source="test",
    )
    sim = Capped(sc, record_frames=False)
    sim.setup()
    sim.shutdown()
    assert sim.base.planner_params == PlannerParams(time_limit=0.5, seed=7)
    assert [e["event"] for e in sim.events][:1] == ["plan"]
