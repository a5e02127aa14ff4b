"""The grammar compiler: expected forms, invariants, and preservation of the optimum."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, make
from grammps.mission.compile import compile_mission, is_plannable
from grammps.mission.metric import Metric
from grammps.mission.plannable import Component, Kind, PAnd, POr, PThen
from grammps.mission.reduce import reduce_mission
from grammps.mission.reference import optimum
from mission_gen import METRICS, ROBOTS, costs_for, small_missions, visits, work


def r(name: str) -> Robot:
    return Robot(name)


def g(name: str) -> Goal:
    return Goal(name)


def kinds(m: Mission) -> list[str]:
    return [c.kind.value for c in compile_mission(m).components]


def test_tsp_and_mtsp_recombine() -> None:
    tsp = make(And, [Task(r("R1"), g(x)) for x in ("G1", "G2", "G3")])
    assert kinds(tsp) == ["tsp"]  # type: ignore[arg-type]
    rr = Or((r("R1"), r("R2")))
    mtsp = make(And, [Task(rr, g(x)) for x in ("G1", "G2")])
    assert kinds(mtsp) == ["mtsp"]  # type: ignore[arg-type]


def test_slide_example() -> None:
    m = Then(
        (
            Task(Or((r("R1"), r("R2"))), And(tuple(g(f"G{i}") for i in range(1, 5)))),
            Task(And((r("R1"), r("R2"))), g("G5")),
        )
    )
    p = compile_mission(m)
    assert isinstance(p.root, PThen)
    first, second = p.root.parts
    assert isinstance(first, Component) and first.kind is Kind.MTSP
    assert set(first.goals) == {"G1", "G2", "G3", "G4"}
    assert isinstance(second, PAnd)
    assert [c.kind for c in second.parts if isinstance(c, Component)] == [Kind.GO, Kind.GO]


def test_trash_example_is_one_sequence_with_a_choice_per_robot() -> None:
    m = Task(
        Or((And((r("R1"), r("R2"))), r("R3"))),
        Then((g("G1"), Or((g("G2"), g("G3"))))),
    )
    p = compile_mission(m)
    assert isinstance(p.root, POr)
    team, alone = p.root.parts
    assert isinstance(team, PAnd) and isinstance(alone, Component)
    assert kinds(m) == ["gtsp", "gtsp", "gtsp"]
    assert alone.text() == "R3(G1 -> (G2 | G3))"
    assert is_plannable(p)


def test_same_robot_sequence_becomes_route() -> None:
    m = Then((Task(r("R1"), g("G1")), Task(r("R1"), g("G2")), Task(r("R1"), g("G3"))))
    p = compile_mission(m)
    assert isinstance(p.root, Component) and p.root.kind is Kind.ROUTE
    assert p.root.goals == ("G1", "G2", "G3")


def test_n_shape_needs_edges() -> None:
    # (R2(G2) -> R1(G3)) & (R1(G1) -> R3(G4)): the spec's "N" shape
    m = And(
        (
            Then((Task(r("R2"), g("G2")), Task(r("R1"), g("G3")))),
            Then((Task(r("R1"), g("G1")), Task(r("R3"), g("G4")))),
        )
    )
    p = compile_mission(m)
    assert isinstance(p.root, PAnd)
    assert len(p.root.edges) == 2
    assert sorted(kinds(m)) == ["go", "go", "tsp"]
    assert is_plannable(p)


def test_choice_of_goal_inside_a_conflict_stays_a_choice() -> None:
    m = And((Task(r("R1"), Or((g("G1"), g("G2")))), Task(r("R1"), g("G3"))))
    p = compile_mission(m)
    assert isinstance(p.root, Component) and p.root.kind is Kind.GTSP
    assert p.root.groups == (((0,), (1,)),)
    assert p.root.text() == "R1((G1 | G2) & G3)"


# -- property: compiling preserves the reference optimum -------------------------------------


def _assert_same_optimum(m: Mission, seed: int) -> None:
    p = compile_mission(m)
    assert is_plannable(p), p
    costs = costs_for(seed)
    metric = METRICS[seed % len(METRICS)]
    want = optimum(m, costs, metric, ROBOTS)
    got = optimum(p, costs, metric, ROBOTS)
    if want is None:
        assert got is None
    else:
        assert got is not None
        assert math.isclose(got.cost, want.cost, rel_tol=1e-9, abs_tol=1e-12), (m, want, got)


@settings(
    max_examples=350,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(small_missions(), st.integers(0, 10_000))
def test_compile_preserves_optimum(m: Mission, seed: int) -> None:
    from hypothesis import assume

    assume(visits(m) <= 7 and work(m) <= 3000)
    _assert_same_optimum(m, seed)


@pytest.mark.parametrize("seed", range(40))
def test_reduced_mission_has_the_same_optimum(seed: int) -> None:
    rng = random.Random(seed)
    m = Task(
        Or((r("R1"), r("R2"))) if rng.random() < 0.5 else And((r("R1"), r("R2"))),
        make(rng.choice([And, Then]), [g("G1"), Or((g("G2"), g("G3")))]),
    )
    costs = costs_for(seed)
    a = optimum(m, costs, Metric(), ROBOTS)  # type: ignore[arg-type]
    b = optimum(reduce_mission(m), costs, Metric(), ROBOTS)  # type: ignore[arg-type]
    assert (a is None) == (b is None)
    if a and b:
        assert a.cost == b.cost
