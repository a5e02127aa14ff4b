"""The mission planner against the reference evaluator: same optimum, honest costs."""

from __future__ import annotations

import math
import os

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from grammps.mission.ast import Mission
from grammps.mission.reference import evaluate_routes, optimum
from grammps.planner.planner import MissionPlanner, PlannerParams
from mission_gen import METRICS, ROBOTS, costs_for, small_missions, visits, work


def _check(m: Mission, seed: int) -> None:
    costs = costs_for(seed)
    metric = METRICS[seed % len(METRICS)]
    want = optimum(m, costs, metric, ROBOTS)
    planner = MissionPlanner(m, ROBOTS, costs, metric, PlannerParams(time_limit=30.0))
    plan = planner.plan()
    if want is None:
        assert plan.cost is None
        return
    if plan.cost is None:
        # an unreachable goal set aside: only allowed when the reference needs it too
        assert plan.unreachable
        assert math.isinf(want.cost) or any(
            math.isinf(costs.robot_to_goal(rb, u.goal)) for u in plan.unreachable for rb in ROBOTS
        )
        return
    assert plan.optimal
    assert math.isclose(plan.cost, want.cost, rel_tol=1e-9, abs_tol=1e-12), (m, plan, want)
    # the routes it gives evaluate, under the reference semantics, to the cost it reports
    got = evaluate_routes(m, costs, plan.routes, metric)
    assert math.isclose(got, plan.cost, rel_tol=1e-9, abs_tol=1e-12), (m, plan, got)


@settings(
    max_examples=int(os.environ.get("GRAMMPS_EXAMPLES", "300")),
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(small_missions(), st.integers(0, 10_000))
def test_planner_matches_reference(m: Mission, seed: int) -> None:
    assume(visits(m) <= 6 and work(m) <= 2000)
    _check(m, seed)
