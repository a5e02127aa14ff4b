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
routes; it is how every plan's cost is computed, whatever found it, and :func:`timeline` does the
same from legs and precedences given directly (without cost matrices, for whole missions).

Costs are checked for range: a plan whose value cannot be represented in float64 (legs, sums or
metric weights near ``1e308``) raises :class:`CostRangeError` rather than turning into ``inf``
and so into a false "infeasible".
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from grammps.errors import InputError
from grammps.mission.metric import INF, Metric

__all__ = [
    "MAX_VALUE",
    "NO_INCUMBENT_GRACE",
    "CostRangeError",
    "FlatProblem",
    "FlatSolution",
    "SearchTimeout",
    "check_range",
    "evaluate",
    "solve_exact",
    "timeline",
    "value_bound",
]

#: Largest plan value (and bound on any execution's value) the searches work with: a sixteenth
#: of the largest float, so that the sums and products of a search stay finite.
MAX_VALUE = sys.float_info.max / 16

#: Seconds the exact search may run past its deadline while it has no solution at all yet.
NO_INCUMBENT_GRACE = 0.05


class CostRangeError(InputError, ValueError):
    """Costs, speeds or metric weights whose plan values do not fit in a float64.

    A sum of finite costs that overflows to ``inf`` would otherwise look like an unreachable
    goal. Both an :class:`~grammps.errors.InputError` (exit status 2 on the command line) and a
    ``ValueError``.
    """


def value_bound(max_leg: float, visits: int, clock: float, metric: Metric) -> float:
    """An upper bound on the value of any execution of ``visits`` visits.

    ``max_leg`` is the longest finite leg time, ``clock`` the latest entry clock or release.
    Every completion time is at most ``clock + visits * max_leg`` (a chain of legs), and so is
    the total travel time.
    """
    span = clock + visits * max_leg
    # a zero weight ignores its term even when that term overflows (0 * inf is nan)
    a = metric.alpha * span if metric.alpha else 0.0
    b = metric.beta * visits * max_leg if metric.beta else 0.0
    return a + b


def _shown(v: float) -> str:
    return f"{v:.3g}" if math.isfinite(v) else f"beyond {sys.float_info.max:.3g}"


def _range_error(what: str, bound: float) -> CostRangeError:
    return CostRangeError(
        f"{what}: plan values up to {_shown(bound)} do not fit the float range (at most "
        f"{MAX_VALUE:.3g}); scale the costs down (e.g. kilometres instead of metres), the "
        "speeds up, or the metric weights down"
    )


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


def check_range(p: FlatProblem, metric: Metric) -> None:
    """Raise :class:`CostRangeError` when an execution of ``p`` may not be representable."""
    n = len(p.slot_goal)
    if n == 0:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        speed = np.asarray(p.speed, dtype=np.float64)
        start = np.where(np.isfinite(p.start_cost), p.start_cost, 0.0)
        legs = start.max(axis=1, initial=0.0) / speed
        goal = np.asarray(p.goal_cost, dtype=np.float64)
        gmax = float(np.where(np.isfinite(goal), goal, 0.0).max(initial=0.0))
        max_leg = max(float(legs.max(initial=0.0)), gmax / float(speed.min(initial=INF)))
    clock = max([*p.entry_clock, p.release])
    bound = value_bound(max_leg, n, clock, metric)
    if not bound <= MAX_VALUE:
        raise _range_error("the costs, speeds and metric weights", bound)


def timeline(
    routes: Sequence[Sequence[tuple[int, float]]],
    preds: Mapping[int, Sequence[int]],
    entry_clock: Sequence[float],
    release: float,
    metric: Metric,
) -> FlatSolution | None:
    """The spec's timeline of routes given as legs; None when infeasible.

    Parameters
    ----------
    routes
        Per robot, its visits in order as ``(node, leg time)``: the node names the visit, the
        leg is the time from the robot's previous position (``inf``: unreachable).
    preds
        ``node -> nodes`` that must complete before it. A node on no route is a *barrier*: it
        completes when all its predecessors have (so "all of A before all of B" costs
        ``|A| + |B|`` entries, not ``|A| * |B|``).
    entry_clock, release
        Each robot's clock at entry; no visit completes before ``release``.

    Returns
    -------
    FlatSolution | None
        Completion times of the visits (by node), the cost terms and exit clocks; None when a
        leg is unreachable or the precedences and routes wait on each other in a cycle.

    Raises
    ------
    CostRangeError
        When the legs are finite but the plan's value overflows.
    """
    leg_of: dict[int, float] = {}
    robot_of: dict[int, int] = {}
    route_prev: dict[int, int] = {}
    travel = 0.0
    for r, rt in enumerate(routes):
        prev = -1
        for node, leg in rt:
            if math.isinf(leg):
                return None
            travel += leg
            leg_of[node] = leg
            robot_of[node] = r
            route_prev[node] = prev
            prev = node
    nodes: dict[int, list[int]] = {s: [] for s in leg_of}
    for b, ps in preds.items():
        nodes.setdefault(b, []).extend(ps)
    for ps in list(nodes.values()):
        for q in ps:
            nodes.setdefault(q, [])
    indeg = {s: len(ps) + (route_prev.get(s, -1) >= 0) for s, ps in nodes.items()}
    succ: dict[int, list[int]] = {s: [] for s in nodes}
    for s, ps in nodes.items():
        for q in ps:
            succ[q].append(s)
        q = route_prev.get(s, -1)
        if q >= 0:
            succ[q].append(s)
    ready = [s for s, d in indeg.items() if d == 0]
    done: dict[int, float] = {}
    while ready:
        s = ready.pop()
        if s in leg_of:
            prev = route_prev[s]
            t = (entry_clock[robot_of[s]] if prev < 0 else done[prev]) + leg_of[s]
            t = max(t, release)
        else:
            t = release  # a barrier: the latest of its predecessors
        for q in nodes[s]:
            t = max(t, done[q])
        done[s] = t
        for w in succ[s]:
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    if len(done) != len(nodes):
        return None
    exit_clock = [done[rt[-1][0]] if rt else float(entry_clock[r]) for r, rt in enumerate(routes)]
    makespan = max(exit_clock, default=0.0)
    cost = metric.cost(makespan, travel)
    if not (math.isfinite(cost) and cost <= MAX_VALUE):
        raise _range_error("the plan's legs are finite but its value overflows", cost)
    return FlatSolution(
        [[node for node, _ in rt] for rt in routes],
        {s: done[s] for s in leg_of},
        makespan,
        travel,
        cost,
        exit_clock,
    )


def evaluate(
    p: FlatProblem, routes: Sequence[Sequence[int]], metric: Metric
) -> FlatSolution | None:
    """The timeline of given routes; None when infeasible (unreachable leg or wait cycle).

    Raises :class:`CostRangeError` when a finite cost gives an infinite leg time (a tiny
    speed) or the plan's value overflows.
    """
    legs: list[list[tuple[int, float]]] = []
    for r, rt in enumerate(routes):
        pos = p.entry_pos[r]
        out: list[tuple[int, float]] = []
        for s in rt:
            g = p.slot_goal[s]
            leg = p.leg(r, pos, g)
            if math.isinf(leg):
                c = p.start_cost[r, g] if pos < 0 else p.goal_cost[pos, g]
                if math.isfinite(c):
                    raise _range_error(f"cost {float(c):.3g} at speed {p.speed[r]:.3g}", leg)
                return None
            out.append((s, leg))
            pos = g
        legs.append(out)
    preds: dict[int, list[int]] = {}
    visited = {s for rt in routes for s in rt}
    for a, b in p.prec:
        if a in visited and b in visited:
            preds.setdefault(b, []).append(a)
    return timeline(legs, preds, p.entry_clock, p.release, metric)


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
    passes ``deadline`` (checked every few nodes); while it has found no solution at all it
    goes on for up to :data:`NO_INCUMBENT_GRACE` seconds more. Raises :class:`CostRangeError`
    when the problem's values may not fit the float range (:func:`check_range`).
    """
    n = len(p.slot_goal)
    m = p.n_robots
    check_range(p, metric)
    preds = [0] * n
    for a, b in p.prec:
        preds[b] |= 1 << a
    # for the bound: the cheapest way into each slot's goal, from another goal (per robot)
    # and from anywhere (over its robots); a leg to the goal it is at costs 0
    sg = np.asarray(p.slot_goal, dtype=np.int64)
    G = np.asarray(p.goal_cost, dtype=np.float64)[np.ix_(sg, sg)].copy()
    G[sg[:, None] == sg[None, :]] = 0.0
    np.fill_diagonal(G, INF)
    into = G.min(axis=0, initial=INF)
    via_goal = [[INF] * n for _ in range(m)]
    min_in = [INF] * n
    for s in range(n):
        g = p.slot_goal[s]
        for r in p.slot_robots[s]:
            via = float(into[s]) / float(p.speed[r])
            via_goal[r][s] = via
            min_in[s] = min(min_in[s], via, p.leg(r, p.entry_pos[r], g))
    if any(math.isinf(v) for v in min_in):
        return None
    hard = INF if deadline is None else deadline + NO_INCUMBENT_GRACE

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
        if deadline is not None and counter[0] & 7 == 0:
            now = time.perf_counter()
            # without any solution yet the search may overrun a little to find one
            if now > deadline and (best_routes is not None or now > hard):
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
