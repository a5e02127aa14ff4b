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
from mission_gen import (
    METRICS,
    ROBOTS,
    choice_missions,
    costs_for,
    small_missions,
    visits,
    work,
)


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


# -- choices inside conjunctions with shared robots: choice groups, never enumerated ---------


def visit(robot: str, goal: str) -> Task:
    return Task(r(robot), g(goal))


def choice(robot: str, *goals: str) -> Task:
    return Task(r(robot), make(Or, [g(x) for x in goals]))  # type: ignore[arg-type]


def test_choices_sharing_a_robot_are_one_gtsp_not_one_component_per_combination() -> None:
    m = make(And, [choice("R1", f"G{2 * i + 1}", f"G{2 * i + 2}") for i in range(12)])
    p = compile_mission(m)  # type: ignore[arg-type]
    assert is_plannable(p)
    assert [c.kind for c in p.components] == [Kind.GTSP]  # (4096 tsp components before)
    (c,) = p.components
    assert len(c.slots) == 24 and c.groups == tuple(((2 * i,), (2 * i + 1,)) for i in range(12))
    assert c.to_dict()["groups"][0] == [[0], [1]]


def test_choices_of_several_robots_split_per_robot_with_edges() -> None:
    m = And((choice("R1", "G1", "G2"), choice("R2", "G1", "G2"), Then((visit("R1", "G3"),
             visit("R2", "G4")))))  # fmt: skip
    p = compile_mission(m)
    assert is_plannable(p) and isinstance(p.root, PAnd)
    assert [c.kind for c in p.components] == [Kind.GTSP, Kind.GTSP]
    assert [c.text() for c in p.components] == ["R1((G1 | G2) & G3)", "R2((G1 | G2) & G4)"]
    (e,) = p.root.edges
    assert (e.before, e.after) == ((0, 2), (1, 2))


def test_an_order_across_robots_into_a_choice_keeps_one_gmtsp() -> None:
    m = And((Then((choice("R1", "G1", "G2"), visit("R2", "G3"))), visit("R1", "G4")))
    (c,) = compile_mission(m).components
    assert c.kind is Kind.GMTSP and c.groups == (((0,), (1,)),)
    assert set(c.before) == {(0, 2), (1, 2)}


def test_a_chain_of_choices_on_one_robot_is_one_gtsp() -> None:
    m = make(Then, [choice("R1", f"G{2 * i + 1}", f"G{2 * i + 2}") for i in range(3)])
    p = compile_mission(m)  # type: ignore[arg-type]
    assert [c.kind for c in p.components] == [Kind.GTSP]
    c = p.components[0]
    assert c.text() == "R1((G1 | G2) -> (G3 | G4) -> (G5 | G6))"
    assert len(c.before) == 8  # every member of a step before every member of the next


def test_a_choice_of_sequences_sharing_robots_is_a_group_of_options() -> None:
    seq = Then((visit("R1", "G1"), visit("R2", "G2")))
    m = And((Or((seq, visit("R2", "G3"))), visit("R2", "G4")))
    p = compile_mission(m)
    (c,) = p.components
    assert c.kind is Kind.GMTSP and c.groups == (((0, 1), (2,)),) and c.before == ((0, 1),)
    assert c.text() == "((R1(G1) & R2(G2)) | R2(G3)) & R2(G4) with G1 before G2"


def test_a_choice_nested_in_a_branch_expands_locally() -> None:
    m = And((Task(r("R1"), Or((Then((g("G1"), Or((g("G2"), g("G3"))))), g("G4")))),
             visit("R1", "G5")))  # fmt: skip
    (c,) = compile_mission(m).components
    assert c.kind is Kind.GTSP
    assert [[[c.slots[i].goal for i in o] for o in grp] for grp in c.groups] == [
        [["G1", "G2"], ["G1", "G3"], ["G4"]]
    ]


def test_too_many_nested_options_distribute_then_are_refused() -> None:
    from grammps.mission.compile import MAX_ALTERNATIVES, MissionTooLargeError

    k = MAX_ALTERNATIVES.bit_length()  # 2**k > MAX_ALTERNATIVES combinations in one option
    many = make(And, [choice("R1", f"H{2 * i}", f"H{2 * i + 1}") for i in range(k)])
    one = And((Or((many, visit("R2", "X"))), visit("R1", "G")))  # type: ignore[arg-type]
    p = compile_mission(one)
    assert isinstance(p.root, POr) and is_plannable(p)
    assert sum(len(c.slots) for c in p.components) == 2 * k + 3
    wide = make(Or, [many, *(visit("R2", f"X{j}") for j in range(9))])
    worse = make(And, [wide, wide, visit("R1", "G")])  # 10 * 10 branches > MAX_BRANCHES
    with pytest.raises(MissionTooLargeError, match="too large"):
        compile_mission(worse)  # type: ignore[arg-type]


def test_orders_are_stated_minimally() -> None:
    # consecutive parts on one robot: last visits of one part before the first of the next
    m = Then((Task(r("R1"), And((g("G1"), g("G2")))), visit("R1", "G3"),
              Task(r("R1"), And((g("G4"), g("G5"))))))  # fmt: skip
    (c,) = compile_mission(m).components
    assert c.kind is Kind.ORDERED_TSP
    assert sorted(c.before) == [(0, 2), (1, 2), (2, 3), (2, 4)]  # (8 pairs before)


def test_a_robots_order_through_another_robot_is_its_hasse_diagram() -> None:
    m = And((Then((visit("R1", "G1"), visit("R2", "G2"), visit("R1", "G3"))), visit("R1", "G4")))
    p = compile_mission(m)
    assert is_plannable(p) and isinstance(p.root, PAnd)
    r1 = next(c for c in p.components if c.robots == ("R1",))
    assert r1.kind is Kind.ORDERED_TSP and r1.goals == ("G1", "G3", "G4")
    assert r1.before == ((0, 1),)  # G1 before G3, through R2's visit
    assert len(p.root.edges) == 2


def test_long_sequences_and_conjunctions_compile_in_linear_time() -> None:
    # generous bounds (the benchmark measures the goals): the earlier compiler took hours on
    # the sequence (n**4) and minutes on the conjunction (n**2)
    import time

    seq = make(Then, [visit("R1", f"G{i}") for i in range(2000)])
    conj = make(And, [visit("R1", f"G{i}") for i in range(20_000)])
    t = time.perf_counter()
    p = compile_mission(seq)  # type: ignore[arg-type]
    assert [c.kind for c in p.components] == [Kind.ROUTE]
    q = compile_mission(conj)  # type: ignore[arg-type]
    assert [c.kind for c in q.components] == [Kind.TSP]
    assert time.perf_counter() - t < 10.0


@settings(
    max_examples=250,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(choice_missions(), st.integers(0, 10_000))
def test_compile_preserves_optimum_with_shared_choices(m: Mission, seed: int) -> None:
    from hypothesis import assume

    assume(visits(m) <= 7 and work(m) <= 3000)
    _assert_same_optimum(m, seed)
