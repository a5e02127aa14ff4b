"""Random small missions and cost tables for property tests (shared by several test files)."""

from __future__ import annotations

import math
import random

from hypothesis import strategies as st

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, make
from grammps.mission.metric import Metric
from grammps.mission.reference import TableCosts, VisitNet

ROBOTS = ["R1", "R2", "R3"]
GOALS = ["G1", "G2", "G3", "G4", "G5"]


def r(name: str) -> Robot:
    return Robot(name)


def g(name: str) -> Goal:
    return Goal(name)


def _robot_exprs(draw: st.DrawFn, depth: int) -> Robot | And | Or:
    if depth == 0 or draw(st.integers(0, 2)) == 0:
        return r(draw(st.sampled_from(ROBOTS)))
    op = draw(st.sampled_from([And, Or]))
    parts = [_robot_exprs(draw, depth - 1) for _ in range(draw(st.integers(2, 3)))]
    return make(op, parts)  # type: ignore[return-value]


def _goal_exprs(draw: st.DrawFn, depth: int) -> Goal | And | Or | Then:
    if depth == 0 or draw(st.integers(0, 2)) == 0:
        return g(draw(st.sampled_from(GOALS)))
    op = draw(st.sampled_from([And, Or, Then]))
    parts = [_goal_exprs(draw, depth - 1) for _ in range(draw(st.integers(2, 3)))]
    return make(op, parts)  # type: ignore[return-value]


@st.composite
def small_missions(draw: st.DrawFn) -> Mission:
    def mission(depth: int) -> Mission:
        if depth == 0 or draw(st.integers(0, 2)) == 0:
            return Task(_robot_exprs(draw, 1), _goal_exprs(draw, 2))
        op = draw(st.sampled_from([And, Or, Then]))
        parts = [mission(depth - 1) for _ in range(draw(st.integers(2, 3)))]
        return make(op, parts)  # type: ignore[return-value]

    return mission(2)


def visits(m: Mission) -> int:
    return sum(1 for k in VisitNet.from_mission(m).kinds if k == "visit")


def work(m: Mission) -> float:
    """A rough count of executions, to keep the brute force small."""
    net = VisitNet.from_mission(m)
    per_robot: dict[str | None, int] = {}
    for k, rb in zip(net.kinds, net.robot, strict=True):
        if k == "visit":
            per_robot[rb] = per_robot.get(rb, 0) + 1
    return math.prod(math.factorial(n) for n in per_robot.values()) * 2 ** net.kinds.count("or")


def costs_for(seed: int) -> TableCosts:
    rng = random.Random(seed)
    style = rng.choice(["euclid", "table", "unreachable"])
    names = ROBOTS + GOALS
    pos = {n: (rng.uniform(0, 10), rng.uniform(0, 10)) for n in names}
    rc: dict[str, dict[str, float]] = {}
    gc: dict[str, dict[str, float]] = {}
    for a in ROBOTS:
        rc[a] = {b: math.dist(pos[a], pos[b]) for b in GOALS}
    for a in GOALS:
        gc[a] = {b: math.dist(pos[a], pos[b]) for b in GOALS}
    if style != "euclid":
        for tab in (rc, gc):
            for a in tab:
                for b in tab[a]:
                    if a != b:
                        tab[a][b] = float(rng.randint(1, 9))
    if style == "unreachable":
        for _ in range(3):
            rc[rng.choice(ROBOTS)][rng.choice(GOALS)] = math.inf
    speeds = {a: rng.choice([1.0, 1.0, 0.5, 2.0]) for a in ROBOTS}
    return TableCosts(rc, gc, speeds)


METRICS = [Metric(1.0, 0.0), Metric(0.0, 1.0), Metric(1.0, 0.5)]


@st.composite
def choice_missions(draw: st.DrawFn) -> Mission:
    """Conjunctions whose parts share robots and hold choices: ``r(g | g)`` parts (several
    robots), robot choices, ``->`` chains of choices, ``|`` of sequences, nested choices."""

    def goals(k: int) -> list[Goal]:
        return [g(x) for x in draw(st.lists(st.sampled_from(GOALS), min_size=k, max_size=k))]

    def robot() -> Robot | Or:
        if draw(st.integers(0, 4)) == 0:
            a, b = draw(st.lists(st.sampled_from(ROBOTS), min_size=2, max_size=2, unique=True))
            return Or((r(a), r(b)))
        return r(draw(st.sampled_from(ROBOTS)))

    def goal_expr() -> Goal | Or | Then:
        k = draw(st.integers(0, 4))
        if k == 0:
            return goals(1)[0]
        if k == 3:
            return Then((goals(1)[0], make(Or, goals(2))))  # type: ignore[arg-type]
        return make(Or, goals(draw(st.integers(2, 3))))  # type: ignore[return-value]

    def part(depth: int) -> Mission:
        k = 0 if depth == 0 else draw(st.integers(0, 4))
        if k <= 2:
            return Task(robot(), goal_expr())
        op = Then if k == 3 else Or
        return make(op, [part(depth - 1) for _ in range(2)])  # type: ignore[return-value]

    return make(And, [part(1) for _ in range(draw(st.integers(2, 3)))])  # type: ignore[return-value]
