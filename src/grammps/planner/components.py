"""Component solvers: a flat problem (one component from an entry state) to routes.

Dispatch is on the problem's structure, not on the component's kind label (a component
changes shape as goals are reached and robots fail):

* one slot: the best of its robots (a lookup per robot);
* anything small enough: exact branch and bound (:func:`grammps.planner.flat.solve_exact`);
* beyond that: the TSP / MTSP solvers (exact dynamic programming below their calibrated
  switch size, annealing above it), warm-started from the previous solution when replanning.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

from grammps.mission.metric import Metric
from grammps.planner.flat import FlatProblem, SearchTimeout, evaluate, solve_exact

__all__ = ["EXACT_BNB_SLOTS", "solve"]

#: flat problems up to this many slots are solved by branch and bound
EXACT_BNB_SLOTS = 7


def _single(p: FlatProblem, metric: Metric) -> tuple[list[list[int]], bool] | None:
    best: tuple[float, int] | None = None
    for r in p.slot_robots[0]:
        routes: list[list[int]] = [[] for _ in range(p.n_robots)]
        routes[r] = [0]
        ev = evaluate(p, routes, metric)
        if ev is not None and (best is None or ev.cost < best[0]):
            best = (ev.cost, r)
    if best is None:
        return None
    routes = [[] for _ in range(p.n_robots)]
    routes[best[1]] = [0]
    return routes, True


def solve(
    p: FlatProblem,
    metric: Metric,
    *,
    time_limit: float,
    seed: int = 0,
    warm_start: Sequence[Sequence[int]] | None = None,
) -> tuple[list[list[int]], bool] | None:
    """Routes (slot indices per robot) for ``p`` and whether they are proved optimal.

    None when the problem has no feasible execution.
    """
    n = len(p.slot_goal)
    if n == 1:
        return _single(p, metric)
    deadline = time.perf_counter() + time_limit
    if n <= EXACT_BNB_SLOTS or not _has_tsp_solvers():
        ub = math.inf
        if warm_start is not None:
            ev = evaluate(p, warm_start, metric)
            if ev is not None:
                ub = ev.cost * (1 + 1e-12) + 1e-12
        try:
            fs = solve_exact(p, metric, upper_bound=ub, deadline=deadline)
        except SearchTimeout as t:
            fs = t.incumbent
            if fs is None and warm_start is not None and math.isfinite(ub):
                return [list(rt) for rt in warm_start], False
            return None if fs is None else (fs.routes, False)
        if fs is None and math.isfinite(ub) and warm_start is not None:
            return [list(rt) for rt in warm_start], True
        return None if fs is None else (fs.routes, True)
    raise NotImplementedError  # pragma: no cover - replaced when the TSP solvers land


def _has_tsp_solvers() -> bool:
    return False
