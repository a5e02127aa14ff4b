"""Amendments against the reference semantics: the remaining mission as text, and a new mission
in place of what is left (docs/mission-language.md, "Amendments")."""

from __future__ import annotations

import json
import math
import os
import random
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from grammps.cli import main
from grammps.errors import InputError
from grammps.mission import parse_mission
from grammps.mission.ast import Mission, robots_of
from grammps.mission.costs import EuclideanCosts, TableCosts
from grammps.mission.metric import Metric
from grammps.mission.printer import format_mission
from grammps.mission.reference import optimum
from grammps.planner import EventKind, MissionPlanner, PlannerParams
from mission_gen import (
    GOALS,
    METRICS,
    ROBOTS,
    choice_missions,
    costs_for,
    small_missions,
    visits,
    work,
)

EXAMPLES = int(os.environ.get("GRAMMPS_EXAMPLES", "100"))
PARAMS = PlannerParams(time_limit=30.0)
METRIC = Metric(1.0, 0.5)  # weighted: every robot's driving counts, so optima rarely tie


def _world(seed: int) -> EuclideanCosts:
    rng = random.Random(seed)
    return EuclideanCosts(
        {r: (rng.uniform(0, 10), rng.uniform(0, 10)) for r in ROBOTS},
        {g: (rng.uniform(0, 10), rng.uniform(0, 10)) for g in GOALS},
        {r: rng.choice([1.0, 0.5, 2.0]) for r in ROBOTS},
    )


def _drive(p: MissionPlanner, costs: EuclideanCosts, steps: int, fail: str | None) -> None:
    """Complete up to ``steps`` visits of the plan (robots move onto their goals), failing
    ``fail`` half way."""
    for k in range(steps):
        if fail is not None and k == steps // 2:
            p.robot_failed(fail, float(k))
        p.update_costs()
        plan = p.plan()
        for r, rt in plan.routes.items():
            if rt and r not in p.failed:
                evs = p.goal_reached(r, rt[0], float(k))
                if any(e.kind is EventKind.GOAL_REACHED for e in evs):
                    costs.set_robot_position(r, costs.goals[rt[0]])
                    break
    p.update_costs()


def _state(p: MissionPlanner) -> tuple[object, ...]:
    plan = p.plan()
    return p.plannable, p.remaining_mission(), list(p.visits), set(p.failed), plan.cost, plan.routes


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(
    st.one_of(small_missions(), choice_missions()),
    st.integers(0, 10_000),
    st.integers(0, 4),
    st.sampled_from([None, *ROBOTS]),
)
def test_the_remaining_text_is_what_is_left(
    m: Mission, seed: int, steps: int, fail: str | None
) -> None:
    """The printed remaining mission has the optimum of what is left, and amending with it
    changes neither the plan's cost nor the assignments."""
    assume(visits(m) <= 6 and work(m) <= 2000)
    costs = _world(seed)
    p = MissionPlanner(m, ROBOTS, costs, METRIC, PARAMS)
    _drive(p, costs, steps, fail)
    text = p.remaining_mission()
    before = p.plan()
    if text is None:
        assert p.finished or before.unreachable
        return
    assume(not before.unreachable)  # a visit no robot is left to make is not in the text
    assert before.optimal and before.cost is not None
    want = optimum(parse_mission(text), costs, METRIC, ROBOTS)
    assert want is not None
    assert math.isclose(want.cost, before.cost, rel_tol=1e-9, abs_tol=1e-12), (m, text)
    assignments = p.assignments()
    done = list(p.visits)
    evs = p.amend(text)
    assert [e.kind for e in evs] == [EventKind.AMENDED]
    assert evs[0].data["before"] == text and evs[0].data["mission"] == text
    after = p.plan()
    assert after.cost is not None
    assert math.isclose(after.cost, before.cost, rel_tol=1e-9, abs_tol=1e-12), (m, text)
    assert p.assignments() == assignments, (m, text)
    assert p.visits == done


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(
    small_missions(),
    small_missions(),
    st.integers(0, 10_000),
    st.integers(0, 4),
    st.sampled_from([None, *ROBOTS]),
    st.sampled_from(METRICS),
    st.one_of(st.none(), st.tuples(st.floats(0, 10), st.floats(0, 10))),
)
def test_an_amended_plan_is_the_optimum_from_the_current_state(
    m: Mission,
    new: Mission,
    seed: int,
    steps: int,
    fail: str | None,
    metric: Metric,
    added: tuple[float, float] | None,
) -> None:
    """After some visits (robots moved, maybe one failed), an amendment's plan is the
    reference optimum of the new mission from where the robots stand now; with ``added``,
    its goal G5 is a new goal G6 at that position, brought by the amendment."""
    assume(visits(m) <= 6 and work(m) <= 2000 and visits(new) <= 6 and work(new) <= 2000)
    costs = _world(seed)
    p = MissionPlanner(m, ROBOTS, costs, metric, PARAMS)
    _drive(p, costs, steps, fail)
    text = format_mission(new)
    goals = {}
    if added is not None:
        text = re.sub(r"\bG5\b", "G6", text)
        goals = {"G6": added}
    if any(r in p.failed for r in robots_of(new)):
        was = _state(p)
        with pytest.raises(InputError, match="has failed"):
            p.amend(text, goals)
        assert _state(p) == was
        return
    done = list(p.visits)
    p.amend(text, goals)
    plan = p.plan()
    now = EuclideanCosts(costs.robots, {**costs.goals, **goals}, costs.speeds)
    want = optimum(parse_mission(text), now, metric, ROBOTS)
    assert want is not None and plan.cost is not None
    assert plan.optimal
    assert math.isclose(plan.cost, want.cost, rel_tol=1e-9, abs_tol=1e-12), (text, plan, want)
    assert p.visits == done  # the record keeps what was done before
    assert not p.done  # and the new mission starts with nothing done


def _planner() -> tuple[MissionPlanner, EuclideanCosts]:
    costs = EuclideanCosts(
        {"R1": (0.0, 0.0), "R2": (10.0, 0.0)},
        {"G1": (1.0, 0.0), "G2": (9.0, 0.0), "G3": (5.0, 5.0)},
    )
    p = MissionPlanner(parse_mission("(R1 | R2)(G1 & G2) -> R1(G3)"), ["R1", "R2"], costs)
    return p, costs


@pytest.mark.parametrize(
    "text",
    [
        "R1(G1 & ",  # does not parse
        "R1(G1) & G2",  # a bare name
        "R9(G1)",  # unknown robot
        "R1(G7)",  # unknown goal
        "R1(G1) -> G1(R1)",  # roles swapped
    ],
)
def test_a_bad_amendment_gets_the_command_line_message_and_changes_nothing(
    text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p, _ = _planner()
    p.plan()
    p.goal_reached("R1", "G1", 1.0)
    was = _state(p)
    with pytest.raises(InputError) as err:
        p.amend(text)
    assert _state(p) == was
    scenario = tmp_path / "s.yaml"
    robots = [{"name": "R1", "position": [0, 0]}, {"name": "R2", "position": [10, 0]}]
    goals = [{"name": g, "position": [1, 0]} for g in ("G1", "G2", "G3")]
    scenario.write_text(json.dumps({"robots": robots, "goals": goals}), encoding="utf-8")
    assert main(["compile", text, "--scenario", str(scenario)]) == 2
    assert capsys.readouterr().err == f"grammps compile: {err.value}\n"


def test_a_failed_robot_is_refused_with_a_caret() -> None:
    p, _ = _planner()
    p.plan()
    p.robot_failed("R2", 1.0)
    was = _state(p)
    with pytest.raises(InputError) as err:
        p.amend("R1(G1) &\n  R2(G2)")
    msg = str(err.value)
    assert msg.splitlines()[0] == "<mission>:2:3: robot 'R2' has failed"
    assert msg.splitlines()[2] == "    ^^"
    assert "the robots left: R1" in msg
    assert _state(p) == was
    assert "R2" not in (p.remaining_mission() or "")


def test_new_goals_come_with_positions_and_known_ones_cannot_move() -> None:
    p, costs = _planner()
    p.plan()
    was = _state(p)
    with pytest.raises(InputError, match="'G1' is known at \\(1, 0\\)"):
        p.amend("R1(G1)", goals={"G1": (2.0, 0.0)})
    for bad in [(math.nan, 0.0), "12", (1.0,), (1.0, 2.0, 3.0), (True, 1.0), ("1", "2"), 5, None]:
        with pytest.raises(InputError, match="position must be two finite numbers"):
            p.amend("R1(G8)", goals={"G8": bad})  # type: ignore[dict-item]
    with pytest.raises(InputError, match="not a valid goal name"):
        p.amend("R1(G1)", goals={"8G": (1.0, 0.0)})
    with pytest.raises(InputError, match="unknown goal 'G9'"):
        p.amend("R1(G9)", goals={"G8": (1.0, 0.0)})
    assert _state(p) == was
    evs = p.amend("R2(G9) & R1(G1)", goals={"G9": (10.0, 3.0), "G1": (1.0, 0.0)})
    assert evs[0].to_dict()["goals"] == [
        {"name": "G9", "position": [10.0, 3.0]},
        {"name": "G1", "position": [1.0, 0.0]},
    ]
    plan = p.plan()
    assert plan.routes == {"R1": ["G1"], "R2": ["G9"]}
    assert plan.cost == pytest.approx(3.0)
    assert p.goals["G9"] == (10.0, 3.0)
    assert p.remaining_mission() == "R2(G9) & R1(G1)"
    assert costs.goals.get("G9") is None  # the caller's provider is not changed


def test_completed_visits_stay_in_the_record_and_can_be_written_again() -> None:
    p, _ = _planner()
    plan = p.plan()
    assert plan.routes["R1"][0] == "G1"
    p.goal_reached("R1", "G1", 2.0)
    assert p.remaining_mission() == "(R1 | R2)(G2) -> R1(G3)"
    p.amend("R1(G1 -> G3)", time_=3.0)
    assert p.visits == [("R1", "G1", 2.0)]
    assert p.plan().routes["R1"] == ["G1", "G3"]
    p.goal_reached("R1", "G1", 4.0)
    p.goal_reached("R1", "G3", 9.0)
    assert p.finished and p.remaining_mission() is None
    assert p.visits == [("R1", "G1", 2.0), ("R1", "G1", 4.0), ("R1", "G3", 9.0)]


def test_a_table_planner_needs_costs_for_new_goals() -> None:
    costs = TableCosts({"R1": {"G1": 1.0}}, {})
    p = MissionPlanner(parse_mission("R1(G1)"), ["R1"], costs)
    with pytest.raises(ValueError, match="give a cost provider"):
        p.amend("R1(G2)", goals={"G2": (0.0, 1.0)})
    p.amend("R1(G2)", goals={"G2": (0.0, 1.0)}, costs=TableCosts({"R1": {"G2": 4.0}}, {}))
    assert p.plan().cost == 4.0


def test_a_visit_no_robot_is_left_to_make_is_struck() -> None:
    costs = EuclideanCosts({"R1": (0.0, 0.0), "R2": (1.0, 0.0)}, {"G1": (1.0, 1.0), "G2": (2, 2)})
    p = MissionPlanner(parse_mission("R1(G1) & (R2(G2) | R1(G2))"), ["R1", "R2"], costs)
    p.robot_failed("R2", 0.0)
    assert p.remaining_mission() == "R1(G1 & G2)"
    p = MissionPlanner(parse_mission("R1(G1) & R2(G2)"), ["R1", "R2"], costs)
    p.robot_failed("R2", 0.0)
    assert p.remaining_mission() == "R1(G1)"


@pytest.mark.parametrize(
    "mission",
    [
        "(R1 | R2)(G1 & G2 & G3) -> (R1 & R2)(G4)",
        "(R2(G2) -> R1(G3)) & (R1(G1) -> R3(G4))",
        "R1(G1 | G2) & R1(G3 | G4) & (R1(G5) -> R2(G1 | G2))",
        "((R1 & R2) | R3)(G1 -> (G2 | G3))",
        "(R1 | R2)(G1 -> G2) & R3(G3)",
    ],
)
def test_an_untouched_mission_prints_as_an_equivalent_text(mission: str) -> None:
    costs = _world(7)
    p = MissionPlanner(parse_mission(mission), ROBOTS, costs, METRIC, PARAMS)
    text = p.remaining_mission()
    assert text is not None
    a = optimum(parse_mission(mission), costs, METRIC, ROBOTS)
    b = optimum(parse_mission(text), costs, METRIC, ROBOTS)
    assert a is not None and b is not None
    assert math.isclose(a.cost, b.cost) and a.routes == b.routes, text


def test_the_remaining_text_of_a_large_mission_is_quick() -> None:
    """Linear-ish in the size of what is left (tasks merged once, the order's closure both
    ways by bit sets): a 10,000-goal TSP and a 2,000-goal route print in well under a second
    each (2.5 s and 1 s when tasks were merged pairwise and the order transposed bit by bit)."""
    import time

    from grammps.mission import compile_mission
    from grammps.planner.amend import remaining
    from grammps.planner.progress import Progress

    for sep in (" & ", " -> "):
        n = 10_000 if sep == " & " else 2_000
        text = "R1(" + sep.join(f"G{i}" for i in range(n)) + ")"
        progress = Progress(compile_mission(parse_mission(text)))
        t0 = time.perf_counter()
        out = remaining(progress)
        assert time.perf_counter() - t0 < 0.8, sep
        assert out == text


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(
    st.one_of(small_missions(), choice_missions()),
    st.integers(0, 10_000),
    st.integers(0, 3),
)
def test_amending_with_the_remaining_text_keeps_unreachable_goals_as_they_were(
    m: Mission, seed: int, steps: int
) -> None:
    """On cost tables with unreachable legs (robots do not move: a table is from the start),
    amending with the remaining text keeps the plan's cost (None included) and the goals it
    reports unreachable."""
    assume(visits(m) <= 6 and work(m) <= 2000)
    costs = costs_for(seed)
    p = MissionPlanner(m, ROBOTS, costs, METRIC, PARAMS)
    for k in range(steps):
        plan = p.plan()
        moved = [(r, rt[0]) for r, rt in plan.routes.items() if rt]
        if moved:
            p.goal_reached(*moved[0], float(k))
    before = p.plan()
    text = p.remaining_mission()
    if text is None:
        assert p.finished
        return
    p.amend(text)
    after = p.plan()
    if before.cost is None:
        assert after.cost is None
    else:
        assert after.cost is not None
        assert math.isclose(after.cost, before.cost, rel_tol=1e-9, abs_tol=1e-12), (m, text)
    assert sorted(u.goal for u in after.unreachable) == sorted(u.goal for u in before.unreachable)
