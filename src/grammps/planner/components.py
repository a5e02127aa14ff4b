"""Component solvers: a flat problem (one component from an entry state) to routes.

Dispatch is on the problem's structure, not on the component's kind label (a component
changes shape as goals are reached and robots fail):

* one slot: the best of its robots (a lookup per robot);
* one robot, or several without precedences: the TSP / MTSP solvers (exact dynamic
  programming below their calibrated switch size, heuristics above it), warm-started from the
  previous solution when replanning; a release time that makes a robot wait (inside a
  sequence) floors its first leg;
* several robots with precedences between their visits, or a few slots without tails: exact
  branch and bound (:func:`grammps.planner.flat.solve_exact`) within the time limit;
* choice groups (``gtsp`` / ``gmtsp``): :func:`grammps.planner.gtsp.solve_choices`, which
  uses this dispatch for each plain problem it meets.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from grammps.mission.metric import Metric
from grammps.planner.calibrate import Calibration
from grammps.planner.flat import FlatProblem, SearchTimeout, evaluate, solve_exact
from grammps.planner.gtsp import solve_choices
from grammps.planner.mtsp import SearchParams, solve_mtsp
from grammps.planner.stop import StoppingRule
from grammps.planner.tsp import solve_tsp

__all__ = ["EXACT_BNB_SLOTS", "WARM_PATIENCE", "solve"]

#: flat problems up to this many slots are solved by branch and bound; TSP and MTSP shapes
#: beyond it go to their dynamic programs / heuristics
EXACT_BNB_SLOTS = 2

#: heuristic iterations without improvement before a warm-started replan stops
WARM_PATIENCE = 60


def _single(
    p: FlatProblem, metric: Metric, tails: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[list[list[int]], bool] | None:
    best: tuple[float, int] | None = None
    for r in p.slot_robots[0]:
        routes: list[list[int]] = [[] for _ in range(p.n_robots)]
        routes[r] = [0]
        ev = evaluate(p, routes, metric)
        if ev is None:
            continue
        cost = ev.cost
        if tails is not None:
            cost = _with_tails(p, metric, ev.exit_clock, ev.travel, routes, tails)
        if best is None or cost < best[0]:
            best = (cost, r)
    if best is None:
        return None
    routes = [[] for _ in range(p.n_robots)]
    routes[best[1]] = [0]
    return routes, True


def _with_tails(
    p: FlatProblem,
    metric: Metric,
    exit_clock: Sequence[float],
    travel: float,
    routes: Sequence[Sequence[int]],
    tails: tuple[np.ndarray, np.ndarray],
) -> float:
    """The value of ``routes`` with each robot's tail added (the MTSP solvers' semantics)."""
    tail, idle = tails
    finish = []
    for r, rt in enumerate(routes):
        extra = float(tail[r, rt[-1]] if rt else idle[r]) / float(p.speed[r])
        travel += extra
        finish.append(exit_clock[r] + extra)
    return metric.cost(max(finish, default=0.0), travel)


def _matrices(p: FlatProblem) -> tuple[np.ndarray, np.ndarray]:
    """Slot-level cost matrices: robot entry -> slot ``(m, n)`` and slot -> slot ``(n, n)``."""
    g = np.asarray(p.slot_goal, dtype=np.int64)
    S = np.empty((p.n_robots, len(g)))
    for r in range(p.n_robots):
        e = p.entry_pos[r]
        S[r] = p.start_cost[r, g] if e < 0 else p.goal_cost[e, g]
        if e >= 0:
            S[r, g == e] = 0.0
    D = p.goal_cost[np.ix_(g, g)].copy()
    D[g[:, None] == g[None, :]] = 0.0
    return S, D


def solve(
    p: FlatProblem,
    metric: Metric,
    *,
    time_limit: float,
    seed: int = 0,
    warm_start: Sequence[Sequence[int]] | None = None,
    calibration: Calibration | None = None,
    groups: Sequence[Sequence[Sequence[int]]] | None = None,
    tail: np.ndarray | None = None,
    tail_idle: np.ndarray | None = None,
    stop: StoppingRule | None = None,
) -> tuple[list[list[int]], bool] | None:
    """Routes (slot indices per robot) for ``p`` and whether they are proved optimal.

    None when the problem has no feasible execution. ``calibration`` decides exact or
    heuristic search for the TSP / MTSP solvers (default: theirs). ``groups``: choice groups
    over the slots of ``p`` (groups of options, an option a list of slots; one option of each
    group is visited); the routes then hold the chosen slots only.

    ``tail`` (``(robots, slots)``) and ``tail_idle`` (``(robots,)``) condition the component
    on what follows it: the cost from each slot, when a robot's route ends there, into the
    robot's next visit (and for a robot without a visit here, from its entry to that visit),
    as the TSP / MTSP solvers define them; the optimality reported is then that of the
    conditioned problem. The branch-and-bound shapes (several robots with precedences, up to
    ``EXACT_BNB_SLOTS`` slots without tails) ignore them. A release later than a robot's clock
    (no visit completes before it) is a floor on its first leg's time for the TSP / MTSP
    solvers: exact for min-max and sum, a heuristic for a weighted metric. ``stop``: the
    heuristics' stopping rule (they then run without an iteration patience, until the rule or
    ``time_limit`` stops them, warm-started or not); ``None``: their automatic patience, or
    :data:`WARM_PATIENCE` from a warm start.
    """
    if groups:

        def inner(
            q: FlatProblem, m: Metric, limit: float, sd: int, ws: Sequence[Sequence[int]] | None
        ) -> tuple[list[list[int]] | None, bool]:
            t = time.perf_counter()
            res = solve(q, m, time_limit=limit, seed=sd, warm_start=ws, calibration=calibration)
            if res is None:  # a proof, unless the search stopped at its time limit
                return None, time.perf_counter() - t < limit
            return res

        return solve_choices(
            p, groups, metric, time_limit=time_limit, inner=inner, seed=seed,
            warm_start=warm_start,
        )  # fmt: skip
    n = len(p.slot_goal)
    tails = None
    if tail is not None or tail_idle is not None:
        tails = (
            np.zeros((p.n_robots, n)) if tail is None else np.asarray(tail, dtype=np.float64),
            np.zeros(p.n_robots) if tail_idle is None else np.asarray(tail_idle, np.float64),
        )
    if n == 1:
        return _single(p, metric, tails)
    robots = sorted({r for rs in p.slot_robots for r in rs})
    # A release later than a robot's clock makes its first visit wait (the phase after a
    # rally: robots that arrive early drive ahead and wait at their first goal).
    release_binds = any(p.release > p.entry_clock[r] for r in robots)
    deadline = time.perf_counter() + time_limit
    small = n <= EXACT_BNB_SLOTS and tails is None
    if small or (p.prec and len(robots) > 1):
        return _branch_and_bound(p, metric, time_limit, warm_start)
    S, D = _matrices(p)
    exact_release = True
    if release_binds and metric.alpha > 0:
        # The TSP/MTSP solvers know no release, but for the makespan waiting at the first goal
        # is a first leg of at least ``release - clock``: with that floor on the start costs
        # their makespan is the timeline's (exact for min-max; the sum counts no waits, so a
        # weighted metric sees the wait as travel: a heuristic there).
        clock = np.asarray(p.entry_clock, dtype=np.float64)
        floor = np.maximum(p.release - clock, 0.0) * p.speed
        S = np.maximum(S, floor[:, None])
        exact_release = metric.beta == 0
    # A search with a stopping rule runs until the rule (or its time) says so. Without one, a
    # warm start is already a local optimum of nearly the same problem: a short search around
    # it (little patience) recovers what the change moved.
    params: SearchParams | None = None
    if stop is not None:
        params = SearchParams(patience=0)
    elif warm_start is not None:
        params = SearchParams(patience=WARM_PATIENCE)
    if len(robots) == 1:
        r = robots[0]
        warm = None if warm_start is None else list(warm_start[r])
        sol = solve_tsp(
            S[r], D, tail=None if tails is None else tails[0][r], precedence=p.prec,
            speed=float(p.speed[r]), t0=p.entry_clock[r], metric=metric, seed=seed,
            time_limit=time_limit, warm_start=warm, params=params, calibration=calibration,
            stop=stop,
        )  # fmt: skip
        routes: list[list[int]] = [[] for _ in range(p.n_robots)]
        routes[r] = list(sol.routes[0])
    else:
        eligible = np.zeros((p.n_robots, n), dtype=bool)
        for j, rs in enumerate(p.slot_robots):
            eligible[rs, j] = True
        sol = solve_mtsp(
            S, D, speeds=p.speed, t0=np.asarray(p.entry_clock), eligible=eligible,
            tail=None if tails is None else tails[0],
            tail_idle=None if tails is None else tails[1], metric=metric, seed=seed,
            time_limit=time_limit, warm_start=warm_start, params=params,
            calibration=calibration, stop=stop,
        )  # fmt: skip
        routes = [list(rt) for rt in sol.routes]
    # The timeline is the judge: a route that breaks a precedence or has an unreachable leg is
    # not a solution, whatever the solver says (and an "infeasible" answer from a heuristic is
    # not a proof): the exact search decides then, within the time left.
    # (An unreachable tail only says where a route should not end: the routes still stand.)
    if (sol.feasible or tails is not None) and evaluate(p, routes, metric) is not None:
        return routes, sol.optimal and sol.feasible and exact_release
    if sol.optimal and not sol.feasible and tails is None:
        return None  # the exact search proved there is no feasible route
    left = max(1e-3, deadline - time.perf_counter())
    return _branch_and_bound(p, metric, left, warm_start)


def _branch_and_bound(
    p: FlatProblem,
    metric: Metric,
    time_limit: float,
    warm_start: Sequence[Sequence[int]] | None,
) -> tuple[list[list[int]], bool] | None:
    deadline = time.perf_counter() + time_limit
    ub = math.inf
    if warm_start is not None:
        ev = evaluate(p, warm_start, metric)
        if ev is not None:
            ub = ev.cost * (1 + 1e-12) + 1e-12
    try:
        fs = solve_exact(p, metric, upper_bound=ub, deadline=deadline)
    except SearchTimeout as t:
        if t.incumbent is not None:
            return t.incumbent.routes, False
        if warm_start is not None and math.isfinite(ub):
            return [list(rt) for rt in warm_start], False
        return None
    if fs is None and math.isfinite(ub) and warm_start is not None:
        return [list(rt) for rt in warm_start], True  # nothing beats the warm start
    return None if fs is None else (fs.routes, True)
