"""Flat scheduling problems: slots, robots, precedences — exact search and timeline evaluation.

A :class:`FlatProblem` is what is left of (a part of) a mission once every ``|`` has been
decided: a set of slots (a goal, and the robots that may visit it), precedences between slots,
and each robot's entry state (where it is, its clock) plus a release time before which no visit
of the problem may complete. Its executions are exactly the spec's: each slot is visited by one
of its robots, each robot drives its visits in some order, a visit completes at
``max(arrival, release, completion of its predecessors)``.

:func:`solve_exact` is a depth-first branch-and-bound over those executions. It schedules one
visit at a time, in order of completion time (every execution has such an order, so the search
is complete), with a lower bound on the rest. :func:`evaluate` gives the timeline of given
routes; it is how every plan's cost is computed, whatever found it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from grammps.mission.metric import INF, Metric

__all__ = ["FlatProblem", "FlatSolution", "SearchTimeout", "evaluate", "solve_exact"]


class SearchTimeout(Exception):
    """The exact search ran past its deadline (its incumbent, if any, is attached)."""

    def __init__(self, incumbent: FlatSolution | None) -> None:
        super().__init__("exact search timed out")
        self.incumbent = incumbent


@dataclass
class FlatProblem:
    """Slots, robots, precedences and entry state, with the costs as arrays.

    Parameters
    ----------
    slot_goal
        Goal index of each slot (into the columns of ``start_cost`` and ``goal_cost``).
    slot_robots
        Indices of the robots that may visit each slot.
    prec
        ``(i, j)``: slot ``i`` completes before slot ``j``.
    start_cost
        ``(m, k)``: cost from robot ``r``'s current position to goal ``g``.
    goal_cost
        ``(k, k)``: cost from goal to goal (the diagonal is 0).
    speed
        ``(m,)`` robot speeds.
    entry_pos
        Each robot's entry position: -1 for its current position, else a goal index.
    entry_clock
        Each robot's clock at entry.
    release
        No visit of the problem completes before this time.
    """

    slot_goal: list[int]
    slot_robots: list[list[int]]
    prec: list[tuple[int, int]]
    start_cost: np.ndarray
    goal_cost: np.ndarray
    speed: np.ndarray
    entry_pos: list[int] = field(default_factory=list)
    entry_clock: list[float] = field(default_factory=list)
    release: float = 0.0

    def __post_init__(self) -> None:
        m = len(self.speed)
        if not self.entry_pos:
            self.entry_pos = [-1] * m
        if not self.entry_clock:
            self.entry_clock = [0.0] * m

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.speed)

    def leg(self, r: int, pos: int, g: int) -> float:
        """Travel time of robot ``r`` from ``pos`` (-1: its current position) to goal ``g``."""
        if pos == g:
            return 0.0
        c = self.start_cost[r, g] if pos < 0 else self.goal_cost[pos, g]
        return float(c) / float(self.speed[r])


@dataclass(frozen=True)
class FlatSolution:
    """Per-robot routes (slot indices), completion times, and the cost terms."""

    routes: list[list[int]]
    completion: dict[int, float]
    makespan: float
    travel: float
    cost: float
    exit_clock: list[float]


def evaluate(
    p: FlatProblem, routes: Sequence[Sequence[int]], metric: Metric
) -> FlatSolution | None:
    """The timeline of given routes; None when infeasible (unreachable leg or wait cycle)."""
    preds: dict[int, list[int]] = {s: [] for rt in routes for s in rt}
    legs: dict[int, float] = {}
    robot_of: dict[int, int] = {}
    route_prev: dict[int, int] = {}
    travel = 0.0
    for r, rt in enumerate(routes):
        pos = p.entry_pos[r]
        prev = -1
        for s in rt:
            g = p.slot_goal[s]
            leg = p.leg(r, pos, g)
            if math.isinf(leg):
                return None
            travel += leg
            legs[s] = leg
            robot_of[s] = r
            route_prev[s] = prev
            if prev >= 0:
                preds[s].append(prev)
            prev, pos = s, g
    for a, b in p.prec:
        if a in preds and b in preds:
            preds[b].append(a)
    indeg = {s: len(ps) for s, ps in preds.items()}
    succ: dict[int, list[int]] = {s: [] for s in preds}
    for s, ps in preds.items():
        for q in ps:
            succ[q].append(s)
    ready = [s for s, d in indeg.items() if d == 0]
    done: dict[int, float] = {}
    while ready:
        s = ready.pop()
        prev = route_prev[s]
        t = (p.entry_clock[robot_of[s]] if prev < 0 else done[prev]) + legs[s]
        t = max(t, p.release)
        for q in preds[s]:
            t = max(t, done[q])
        done[s] = t
        for w in succ[s]:
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    if len(done) != len(preds):
        return None
    exit_clock = [done[rt[-1]] if rt else p.entry_clock[r] for r, rt in enumerate(routes)]
    makespan = max(exit_clock, default=0.0)
    return FlatSolution(
        [list(rt) for rt in routes],
        done,
        makespan,
        travel,
        metric.cost(makespan, travel),
        exit_clock,
    )


def solve_exact(
    p: FlatProblem,
    metric: Metric,
    *,
    upper_bound: float = INF,
    deadline: float | None = None,
) -> FlatSolution | None:
    """The optimal execution of ``p`` by branch and bound; None if none is feasible or none
    beats ``upper_bound``.

    Raises :class:`SearchTimeout` (with the best found so far) when ``time.perf_counter()``
    passes ``deadline``.
    """
    n = len(p.slot_goal)
    m = p.n_robots
    preds = [0] * n
    for a, b in p.prec:
        preds[b] |= 1 << a
    # for the bound: the cheapest way into each slot's goal, from another goal (per robot)
    # and from anywhere (over its robots)
    via_goal = [[INF] * n for _ in range(m)]
    min_in = [INF] * n
    for s in range(n):
        g = p.slot_goal[s]
        for r in p.slot_robots[s]:
            via = min((p.leg(r, p.slot_goal[t], g) for t in range(n) if t != s), default=INF)
            via_goal[r][s] = via
            min_in[s] = min(min_in[s], via, p.leg(r, p.entry_pos[r], g))
    if any(math.isinf(v) for v in min_in):
        return None

    alpha, beta = metric.alpha, metric.beta
    best_cost = upper_bound
    best_routes: list[list[int]] | None = None
    pos = list(p.entry_pos)
    clock = list(p.entry_clock)
    routes: list[list[int]] = [[] for _ in range(m)]
    comp = [0.0] * n
    full = (1 << n) - 1
    counter = [0]

    def bound(done: int, makespan: float, travel: float, last: float) -> float:
        lb_m = max(makespan, last)
        lb_s = travel
        for s in range(n):
            if not done >> s & 1:
                lb_s += min_in[s]
                g = p.slot_goal[s]
                arr = INF
                for r in p.slot_robots[s]:
                    arr = min(arr, clock[r] + min(p.leg(r, pos[r], g), via_goal[r][s]))
                lb_m = max(lb_m, arr, p.release)
        return alpha * lb_m + beta * lb_s

    def dfs(done: int, makespan: float, travel: float, last: float) -> None:
        nonlocal best_cost, best_routes
        if done == full:
            c = alpha * makespan + beta * travel
            if c < best_cost:
                best_cost = c
                best_routes = [list(rt) for rt in routes]
            return
        counter[0] += 1
        if deadline is not None and counter[0] & 1023 == 0 and time.perf_counter() > deadline:
            raise SearchTimeout(_finish())
        if bound(done, makespan, travel, last) >= best_cost:
            return
        cands: list[tuple[float, int, int, float]] = []
        for s in range(n):
            if done >> s & 1 or preds[s] & done != preds[s]:
                continue
            ready = p.release
            pm = preds[s]
            while pm:
                low = pm & -pm
                ready = max(ready, comp[low.bit_length() - 1])
                pm ^= low
            g = p.slot_goal[s]
            for r in p.slot_robots[s]:
                leg = p.leg(r, pos[r], g)
                if math.isinf(leg):
                    continue
                t = max(clock[r] + leg, ready)
                if t < last - 1e-12 * max(1.0, abs(last)):
                    continue  # not in completion order: found along another branch
                cands.append((t, s, r, leg))
        cands.sort()
        for t, s, r, leg in cands:
            old_pos, old_clock = pos[r], clock[r]
            pos[r], clock[r] = p.slot_goal[s], t
            routes[r].append(s)
            comp[s] = t
            dfs(done | 1 << s, max(makespan, t), travel + leg, t)
            routes[r].pop()
            pos[r], clock[r] = old_pos, old_clock

    def _finish() -> FlatSolution | None:
        return None if best_routes is None else evaluate(p, best_routes, metric)

    dfs(0, max(p.entry_clock, default=0.0), 0.0, -INF)
    return _finish()
