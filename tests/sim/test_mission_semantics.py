"""Missions in simulation keep the mission's meaning: every visit the plan needs is credited
once, in an order the mission allows, and a feasible mission is completed.

The oracle is the reference semantics' visit net (:mod:`grammps.mission.reference`): the
credited visits, robot by robot and in time, must be one execution of the mission (one choice
of every ``|``, each chosen visit credited exactly once, every precedence respected).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings

from grammps.mission.ast import Mission
from grammps.mission.parser import parse_mission
from grammps.mission.printer import format_mission
from grammps.mission.reference import VisitNet, _choices
from grammps.sim.loop import Simulation
from grammps.sim.result import RunResult
from grammps.sim.scenario import SimScenario
from mission.strategies import missions

ROBOTS = ("R1", "R2")
GOALS = ("G1", "G2", "G3")

#: an open world; G3 is where R2 starts (a robot standing on its goal from the start)
WORLD: dict[str, Any] = {
    "name": "semantics",
    "seed": 0,
    "world": {"size": [16, 12]},
    "robots": [
        {"name": "R1", "position": [2.5, 2.5], "kind": "omni", "speed": 1.5},
        {"name": "R2", "position": [13.5, 9.5], "kind": "omni", "speed": 1.5},
    ],
    "goals": [
        {"name": "G1", "position": [12.0, 3.0]},
        {"name": "G2", "position": [4.0, 9.0]},
        {"name": "G3", "position": [13.5, 9.5]},
    ],
    # --fast-like: coarse steps, short plans
    "sim": {"dt": 0.25, "plan_time_limit": 0.1, "max_time": 150.0},
}


def _scenario(mission: str) -> SimScenario:
    return SimScenario.model_validate({**WORLD, "mission": mission})


def _run(mission: str) -> RunResult:
    return Simulation(_scenario(mission), record_frames=False).run()


def is_execution(mission: Mission, credited: Sequence[dict[str, Any]]) -> bool:
    """Whether the credited visits (robot, goal, time) are one execution of ``mission``.

    Some choice of the ``|`` branches and some matching of the credited visits to its visits
    (robot and goal equal, each visit once) respects every precedence in time. The matching
    is a search with pruning: visits that no precedence tells apart are tried once.
    """
    net = VisitNet.from_mission(mission)
    seq: list[tuple[str, str, float, int]] = []  # robot, goal, time, index in robot's route
    per: dict[str, int] = {}
    for c in credited:  # in the order credited
        r = str(c["robot"])
        seq.append((r, str(c["goal"]), float(c["time"]), per.get(r, 0)))
        per[r] = per.get(r, 0) + 1
    want = sorted((r, g) for r, g, _, _ in seq)
    for visits, prec in _choices(net, net.root):
        if sorted((str(net.robot[v]), str(net.goal[v])) for v in visits) != want:
            continue
        chosen = set(visits)
        prec = list(prec)
        for a, b in net.edges:
            prec += [
                (x, y) for x in net.leaves(a) if x in chosen for y in net.leaves(b) if y in chosen
            ]
        if _match(net, visits, prec, seq):
            return True
    return False


def _match(
    net: VisitNet,
    visits: list[int],
    prec: list[tuple[int, int]],
    seq: list[tuple[str, str, float, int]],
) -> bool:
    after: dict[int, set[int]] = {v: set() for v in visits}
    before: dict[int, set[int]] = {v: set() for v in visits}
    for a, b in prec:
        after[a].add(b)
        before[b].add(a)
    when: dict[int, tuple[float, str, int]] = {}

    def fits(v: int, w: tuple[float, str, int]) -> bool:
        return all(_before(when[a], w) for a in before[v] if a in when) and all(
            _before(w, when[b]) for b in after[v] if b in when
        )

    def go(k: int) -> bool:
        if k == len(seq):
            return True
        r, g, t, i = seq[k]
        w = (t, r, i)
        tried: set[tuple[frozenset[int], frozenset[int]]] = set()
        for v in visits:
            if v in when or net.robot[v] != r or net.goal[v] != g:
                continue
            kind = (frozenset(before[v]), frozenset(after[v]))
            if kind in tried or not fits(v, w):
                continue
            tried.add(kind)
            when[v] = w
            if go(k + 1):
                return True
            del when[v]
        return False

    return go(0)


def _before(a: tuple[float, str, int], b: tuple[float, str, int]) -> bool:
    if a[1] == b[1]:
        return a[2] < b[2]  # the same robot: earlier in its route
    return a[0] <= b[0] + 1e-9


@pytest.mark.parametrize(
    "mission",
    [
        "R1(G1 -> G1)",
        "R1(G1) & R1(G1)",
        "(R1(G1) -> R2(G2)) & (R2(G2) -> R1(G1))",
        "R1(G1 -> G2 -> G1 -> G1)",
        "R2(G3 -> G3)",
        "R2(G3) -> R1(G1) -> R2(G3)",
        # R2 stands on G3 and must wait there, but R1 needs G3 first: R2 makes room
        "(R1 & R2)(G3) -> R2(G3)",
        "(R1 & R2)(G3) -> R1(G2) -> R2(G3 -> G1 -> G1 -> G1) -> (R2 & R2)(G3)",
    ],
)
def test_repeated_visits_complete(mission: str) -> None:
    res = _run(mission)
    assert res.completed, res.summary
    m = parse_mission(mission, robots=ROBOTS, goals=GOALS)
    assert is_execution(m, res.summary["goals_reached"]), res.summary["goals_reached"]
    assert res.summary["mission_time"] < 60


def test_the_log_keeps_each_plan_as_planned() -> None:
    """The routes of a ``plan`` event stay what was planned (visits done later do not
    rewrite the record)."""
    res = _run("R2(G3 -> G2)")  # R2 stands on G3: reached before the next plan
    first = next(e for e in res.events if e["event"] == "plan")
    assert first["routes"]["R2"] == ["G3", "G2"]


def test_the_checker_rejects_a_visit_too_many_or_out_of_order() -> None:
    m = parse_mission("R1(G1) -> R2(G2)", robots=ROBOTS, goals=GOALS)
    ok = [{"robot": "R1", "goal": "G1", "time": 1.0}, {"robot": "R2", "goal": "G2", "time": 2.0}]
    assert is_execution(m, ok)
    assert not is_execution(m, [*ok, {"robot": "R2", "goal": "G2", "time": 3.0}])
    assert not is_execution(m, [{**ok[0], "time": 3.0}, ok[1]])
    assert not is_execution(m, ok[:1])


@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(missions(ROBOTS, GOALS, max_leaves=3, max_robot_leaves=2, max_goal_leaves=3))
def test_every_feasible_mission_completes_with_its_planned_visits(mission: Mission) -> None:
    text = format_mission(mission)
    sim = Simulation(_scenario(text), record_frames=False)
    sim.setup()
    first = sim.base.last_plan
    assert first is not None
    if not first.feasible:  # the planner's verdict: only feasible missions must complete
        return
    res = sim.run()
    assert res.completed, (text, res.summary)
    reached = res.summary["goals_reached"]
    assert is_execution(mission, reached), (text, reached)
    assert res.summary["collisions"] == 0
