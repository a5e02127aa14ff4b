"""The user's navigator of ``docs/simulation.md``, as written there, plugged into a whole run."""

from __future__ import annotations

from contracts.doc_examples import doc_class
from grammps.sim.loop import Simulation
from grammps.sim.navigator import LocalNavigator, NavigatorView
from grammps.sim.scenario import SimRobotSpec, SimScenario
from grammps.sim.vehicle import Command


def test_the_docs_navigator_runs_a_whole_mission() -> None:
    greedy = doc_class("simulation.md", "GreedyNavigator")
    sc = SimScenario.from_data(
        {
            "name": "users-navigator",
            "seed": 5,
            "world": {
                "size": [32, 22],
                "obstacles": [{"type": "rect", "center": [16, 7], "size": [1.5, 12]}],
                "clutter": {"count": 8, "radius": [0.4, 1.0]},
            },
            "robots": [
                {"name": "R1", "position": [2, 4], "kind": "omni", "speed": 1.5},
                {"name": "R2", "position": [2, 18], "kind": "omni", "speed": 1.2},
            ],
            "goals": [
                {"name": "G1", "position": [28, 3]},
                {"name": "G2", "position": [28, 19]},
                {"name": "G3", "position": [10, 11]},
                {"name": "G4", "position": [22, 11]},
            ],
            "mission": "(R1 | R2)(G1 & G2 & G3 & G4)",
        },
        source="test",
    )
    advised: dict[str, int] = {}

    class Counting(greedy):  # type: ignore[misc, valid-type]
        """The docs' navigator, counting the cycles it had the path planners' votes."""

        def __init__(self, name: str) -> None:
            self.name = name
            advised[name] = 0

        def tick(self, view: NavigatorView) -> Command:
            advised[self.name] += view.votes is not None
            cmd: Command = super().tick(view)
            return cmd

    made: list[LocalNavigator] = []

    def factory(spec: SimRobotSpec) -> LocalNavigator:
        made.append(Counting(spec.name))
        return made[-1]

    res = Simulation(sc, navigator_factory=factory, record_frames=False).run()
    s = res.summary
    assert len(made) == 2 and all(isinstance(n, greedy) for n in made)
    assert s["completed"], s
    assert sorted(g["goal"] for g in s["goals_reached"]) == ["G1", "G2", "G3", "G4"]
    assert s["collisions"] == 0 and s["too_close"] == 0
    # the path planners' votes reached both robots' navigators
    assert all(n > 10 for n in advised.values()), advised
