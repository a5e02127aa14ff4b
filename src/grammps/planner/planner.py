"""The central mission planner: optimal plans over the plannable form, and replanning.

The planner holds the compiled mission (:class:`~grammps.mission.plannable.Plannable`) for the
whole life of a mission. Progress is recorded *on* that structure, never by recompiling: reached
slots are marked done (and the ``|`` branches they are in are committed), failed robots are
struck from the slots' robot sets, unreachable slots are set aside while they stay unreachable.
Each :meth:`MissionPlanner.plan` traverses the live part of the structure:

* a component is solved by its component solver (direct for go / choices / routes, exact
  dynamic programming or annealing for TSP and MTSP);
* an ``|`` takes its best branch; an ``&`` of independent parts combines its parts' optima
  (max for ``minmax``, sum for ``sum``);
* a part whose components interact through time (``->``, explicit edges, a weighted metric over
  an ``&``) is solved exactly by branch and bound over its executions
  (:func:`grammps.planner.flat.solve_exact`) when that finishes within its share of the time
  limit, and otherwise piece by piece in order, each from the state the previous leaves and
  conditioned on what follows (tails toward each robot's next goals), then improved as a whole
  (:mod:`grammps.planner.improve`: components re-solved between their neighbours' current
  choices, the whole-mission search over the flat execution, choice switches).

The time limit bounds the whole plan and is a budget: one deadline for the plan, and each part
of the tree (the parts of an ``&`` or ``->``, the branches of an ``|``) gets a share of the time
left in proportion to its slots, so whatever a part does not use passes to the next. Heuristics
run to their share unless they prove their answer (a lower bound) or the stopping rule
(:mod:`grammps.planner.stop`) says more search will not pay; exact dynamic programs run only
when the calibration predicts they fit, the branch and bound stops at its deadline, and an
``|`` whose time is up keeps the best branch so far (the plan is then not optimal). Compiling
or loading the kernels before the first plan of a process is not plan time.

Component solutions are cached by the costs they were computed from, so a replan after a
change re-optimizes only the components whose costs changed, warm-started from their last
solution. Every plan's cost is computed by the spec's timeline from its routes
(:func:`grammps.planner.flat.timeline`), whatever found it; ``optimal`` is true only when every
part of the search was exact or met a lower bound.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from grammps.mission.ast import Mission
from grammps.mission.compile import compile_mission
from grammps.mission.metric import INF, Metric, TravelCosts
from grammps.mission.plannable import Component, PAnd, Plannable, PNode, POr, PThen, SlotRef
from grammps.planner import components as comp_solvers
from grammps.planner import gtsp as choice_solvers
from grammps.planner import improve, mtsp, whole
from grammps.planner.calibrate import Calibration, CalibrationSpec, check_spec, get_calibration
from grammps.planner.flat import (
    CostRangeError,
    FlatProblem,
    FlatSolution,
    SearchTimeout,
    solve_exact,
    timeline,
)
from grammps.planner.live import N_ as _N
from grammps.planner.live import LComp as _LComp
from grammps.planner.live import LGroup as _LGroup
from grammps.planner.live import LNode as _LNode
from grammps.planner.live import choices as _choices
from grammps.planner.live import count_choices as _count_choices
from grammps.planner.live import firsts as _firsts
from grammps.planner.live import mandatory as _mandatory
from grammps.planner.live import needs_kernels as _needs_kernels
from grammps.planner.live import refs as _refs
from grammps.planner.live import robots as _robots
from grammps.planner.live import weight as _weight
from grammps.planner.result import Event, EventKind, Plan, Unreachable
from grammps.planner.stop import DEFAULT_STOPPING, StoppingRule, check_rule
from grammps.planner.whole import WholeParams

__all__ = ["FOLLOW_GOALS", "MissionPlanner", "PlannerParams"]

#: Most goals a component's tails look ahead to, per robot (the nearest of them counts).
FOLLOW_GOALS = 16


@dataclass(frozen=True)
class PlannerParams:
    """Parameters of the mission planner.

    Parameters
    ----------
    time_limit
        Seconds for one whole plan (the search stops and returns its best plan).
    seed
        Seed of the annealing (plans are reproducible for a given seed).
    exact_slots
        Parts with more slots than this are not searched exhaustively as a whole (their
        components still are, where their solvers can).
    replan_share
        Share of ``time_limit`` a warm-started replan of an annealed component may use.
    calibration
        What decides between exact and heuristic search for TSP and MTSP components: a
        :class:`~grammps.planner.calibrate.Calibration`, ``"default"`` (the built-in table),
        ``"machine"`` (this machine's cached measurement) or a calibration file's path.
        ``None``: ``$GRAMMPS_CALIBRATION``, else the built-in table
        (:func:`~grammps.planner.calibrate.get_calibration`).
    stopping
        When a heuristic search stops before its time is up
        (:class:`~grammps.planner.stop.StoppingRule`; default: when its best has not improved
        for half its budget). ``None``: the component solvers' own iteration patience (the
        behaviour before the whole-mission search).
    mission_search
        ``"whole"``: components are conditioned on what precedes and follows them, and a
        coupled part (a ``->``, an ``&`` with edges or under a weighted metric) is improved as
        one flat execution afterwards; ``"parts"``: part by part, each from the state the
        previous one leaves (the behaviour before).
    improve_share
        Share of a coupled part's time kept for the whole-mission search after its first
        plan (``mission_search="whole"``).
    whole
        Parameters of the whole-mission search (:class:`~grammps.planner.whole.WholeParams`).
    """

    time_limit: float = 2.0
    seed: int = 0
    exact_slots: int = 12
    replan_share: float = 0.1
    calibration: CalibrationSpec = None
    stopping: StoppingRule | None = DEFAULT_STOPPING
    mission_search: str = "whole"
    improve_share: float = 0.3
    whole: WholeParams = field(default_factory=WholeParams)

    def __post_init__(self) -> None:
        if not (self.time_limit > 0 and math.isfinite(self.time_limit)):
            raise ValueError("time_limit must be a positive number of seconds")
        if self.exact_slots < 0:
            raise ValueError("exact_slots must be >= 0")
        if not 0 < self.replan_share <= 1:
            raise ValueError("replan_share must be in (0, 1]")
        check_spec(self.calibration)
        if self.stopping is not None:
            check_rule(self.stopping)
        if self.mission_search not in ("whole", "parts"):
            raise ValueError(
                f"mission_search must be 'whole' or 'parts', not {self.mission_search!r}"
            )
        if not 0 <= self.improve_share < 1:
            raise ValueError("improve_share must be in [0, 1)")
        if not isinstance(self.whole, WholeParams):
            raise ValueError("whole must be a WholeParams")


# -- solutions -------------------------------------------------------------------------------


@dataclass
class _Sol:
    routes: dict[str, list[SlotRef]]
    optimal: bool


class MissionPlanner:
    """Plans a mission for a team of robots, and keeps planning as it executes.

    Parameters
    ----------
    mission
        The mission (compiled on the spot) or its plannable form.
    robots
        Every robot of the team (idle ones included), in a fixed order.
    costs
        Travel costs from each robot's *current* position, between goals, and robot speeds.
    metric
        ``Metric()`` is min-max.

    Examples
    --------
    >>> from grammps.mission.costs import TableCosts
    >>> from grammps.mission.ast import And, Goal, Robot, Task
    >>> costs = TableCosts({"R1": {"G1": 2.0, "G2": 5.0}}, {"G1": {"G2": 1.0}}, symmetric=True)
    >>> planner = MissionPlanner(Task(Robot("R1"), And((Goal("G1"), Goal("G2")))), ["R1"], costs)
    >>> plan = planner.plan()
    >>> plan.routes, plan.cost, plan.optimal
    ({'R1': ['G1', 'G2']}, 3.0, True)
    """

    def __init__(
        self,
        mission: Mission | Plannable,
        robots: Sequence[str],
        costs: TravelCosts,
        metric: Metric | None = None,
        params: PlannerParams | None = None,
    ) -> None:
        self.plannable = mission if isinstance(mission, Plannable) else compile_mission(mission)
        self.robots = list(dict.fromkeys(robots))
        missing = [r for r in self.plannable.robots if r not in self.robots]
        if missing:
            raise ValueError(f"the mission names robots not in the team: {missing}")
        self.costs = costs
        self.metric = metric or Metric()
        self.params = params or PlannerParams()
        self.done: dict[SlotRef, tuple[str, float | None]] = {}
        self.failed: set[str] = set()
        self._committed: dict[int, int] = {}  # id(POr node) -> chosen branch index
        self._or_path: dict[int, list[tuple[POr, int]]] = {}
        self._then_path: dict[int, list[tuple[PThen, int]]] = {}
        self._edges_into: dict[SlotRef, list[SlotRef]] = {}
        self._index(self.plannable.root, [], [])
        self._cache: dict[tuple[object, ...], tuple[bytes, _Sol]] = {}
        # the last plan of each coupled part (by its node), the whole-mission search's warm start
        self._whole: dict[int, dict[str, list[SlotRef]]] = {}
        self._memo_rg: dict[tuple[str, str], float] = {}
        self._memo_gg: dict[tuple[str, str], float] = {}
        self._reported: set[Unreachable] = set()
        self._last: Plan | None = None
        self._deadline = 0.0  # the current part's deadline (never past the plan's)
        self._exact = True
        self._warm = False
        self._warm_whole = False
        self._calibration: Calibration | None = None

    # -- structure bookkeeping --------------------------------------------------------------

    def _index(self, n: PNode, ors: list[tuple[POr, int]], thens: list[tuple[PThen, int]]) -> None:
        if isinstance(n, Component):
            self._or_path[n.id] = list(ors)
            self._then_path[n.id] = list(thens)
            return
        if isinstance(n, PAnd):
            for e in n.edges:
                self._edges_into.setdefault(e.after, []).append(e.before)
        for i, p in enumerate(n.parts):
            self._index(
                p,
                [*ors, (n, i)] if isinstance(n, POr) else ors,
                [*thens, (n, i)] if isinstance(n, PThen) else thens,
            )

    def _live(self, n: PNode) -> _LNode | None:
        """The part of ``n`` still to do (None when it is all done)."""
        if isinstance(n, Component):
            if n.one_of and any((n.id, i) in self.done for i in range(len(n.slots))):
                return None
            pending, groups, _ = choice_solvers.live_choices(
                n.groups, len(n.slots), lambda i: (n.id, i) in self.done
            )
            if not pending:
                return None
            pos = {i: k for k, i in enumerate(pending)}
            return _LComp(
                n,
                pending,
                [[r for r in n.slots[i].robots if r not in self.failed] for i in pending],
                [(pos[a], pos[b]) for a, b in n.before if a in pos and b in pos],
                n.one_of,
                [[[pos[i] for i in o] for o in grp] for grp in groups],
            )
        if isinstance(n, POr) and id(n) in self._committed:
            return self._live(n.parts[self._committed[id(n)]])
        parts = [q for q in (self._live(p) for p in n.parts) if q is not None]
        if len(parts) <= 1:
            return parts[0] if parts else None
        op = "and" if isinstance(n, PAnd) else "or" if isinstance(n, POr) else "then"
        edges = []
        if isinstance(n, PAnd):
            edges = [(e.before, e.after) for e in n.edges if e.before not in self.done]
        return _LGroup(op, parts, n, edges)

    def _pending_subtree(self, n: PNode) -> bool:
        return self._live(n) is not None

    def _can_complete(self, ref: SlotRef) -> bool:
        """True when every visit that must precede slot ``ref`` is done."""
        cid, i = ref
        comp = self.plannable.components[cid]
        # a visit of an option not taken never comes (an undecided group still must)
        _, _, dropped = choice_solvers.live_choices(
            comp.groups, len(comp.slots), lambda j: (cid, j) in self.done
        )
        if any(b == i and (cid, a) not in self.done and a not in dropped for a, b in comp.before):
            return False
        if any(p not in self.done for p in self._edges_into.get(ref, [])):
            return False
        for then, k in self._then_path[cid]:
            if any(self._pending_subtree(p) for p in then.parts[:k]):
                return False
        return True

    # -- costs -------------------------------------------------------------------------------

    def _rg(self, r: str, g: str) -> float:
        key = (r, g)
        v = self._memo_rg.get(key)
        if v is None:
            v = float(self.costs.robot_to_goal(r, g))
            self._memo_rg[key] = v
        return v

    def _gg(self, a: str, b: str) -> float:
        if a == b:
            return 0.0
        key = (a, b)
        v = self._memo_gg.get(key)
        if v is None:
            v = float(self.costs.goal_to_goal(a, b))
            self._memo_gg[key] = v
        return v

    def update_costs(self, costs: TravelCosts | None = None) -> None:
        """The costs have changed (robots moved, the map changed): forget the fetched ones.

        Component solutions stay cached; the next :meth:`plan` re-solves only the components
        whose cost matrices differ.
        """
        if costs is not None:
            self.costs = costs
        self._memo_rg.clear()
        self._memo_gg.clear()

    def _problem(
        self,
        slots: Sequence[SlotRef],
        prec: Sequence[tuple[SlotRef, SlotRef]],
        robots_of: dict[SlotRef, list[str]],
        entry: dict[str, tuple[str | None, float]] | None = None,
        release: float = 0.0,
        isolate: bool = False,
    ) -> tuple[FlatProblem, list[str]]:
        """A flat problem over ``slots``; also returns its goal names (by local index).

        ``isolate``: robots that may visit none of the slots enter at clock 0 (they are
        constants of the problem, and a late clock of theirs would flatten its makespan).
        """
        goals = list(dict.fromkeys(self._goal(s) for s in slots))
        gi = {g: k for k, g in enumerate(goals)}
        m, k = len(self.robots), len(goals)
        entry = entry or {}
        involved = {r for s in slots for r in robots_of[s]}
        # Each robot's start row holds its costs from where it enters: its current position,
        # or the goal it entered at; so every robot starts at "position -1".
        start = np.full((m, k), INF)
        for ri, r in enumerate(self.robots):
            at = entry.get(r, (None, 0.0))[0]
            if r in involved:
                for g, j in gi.items():
                    start[ri, j] = self._rg(r, g) if at is None else self._gg(at, g)
        goal = np.zeros((k, k))
        for a, i in gi.items():
            for b, j in gi.items():
                if i != j:
                    goal[i, j] = self._gg(a, b)
        idx = {s: n for n, s in enumerate(slots)}
        rix = {r: n for n, r in enumerate(self.robots)}
        p = FlatProblem(
            slot_goal=[gi[self.plannable.components[c].slots[i].goal] for c, i in slots],
            slot_robots=[[rix[r] for r in robots_of[s]] for s in slots],
            prec=[(idx[a], idx[b]) for a, b in prec if a in idx and b in idx],
            start_cost=start,
            goal_cost=goal,
            speed=np.array([float(self.costs.speed(r)) for r in self.robots]),
            entry_pos=[-1] * m,
            entry_clock=[
                entry.get(r, (None, 0.0))[1] if r in involved or not isolate else 0.0
                for r in self.robots
            ],
            release=release,
        )
        return p, goals

    # -- unreachable slots -------------------------------------------------------------------

    def _dead(self, n: _LNode) -> set[SlotRef]:
        """Slots that no eligible robot can reach, directly or by way of other goals."""
        robots_of = self._robots_of(n)
        goals = list(dict.fromkeys(self._goal(s) for s in robots_of))
        reach: dict[str, set[str]] = {}
        for r in {r for rs in robots_of.values() for r in rs}:
            seen = {g for g in goals if math.isfinite(self._rg(r, g))}
            unseen = [g for g in goals if g not in seen]
            frontier = list(seen)
            while frontier and unseen:  # each goal pair is looked at once at most
                a = frontier.pop()
                left = []
                for b in unseen:
                    if math.isfinite(self._gg(a, b)):
                        seen.add(b)
                        frontier.append(b)
                    else:
                        left.append(b)
                unseen = left
            reach[r] = seen
        return {s for s, rs in robots_of.items() if not any(self._goal(s) in reach[r] for r in rs)}

    def _prune(self, n: _LNode, dead: set[SlotRef], dropped: list[SlotRef]) -> _LNode | None:
        """Take out what cannot be done: infeasible ``|`` branches where another is feasible,
        else the unreachable slots themselves (recorded in ``dropped``)."""
        if isinstance(n, _LComp):
            alive = [k for k, ref in enumerate(n.refs) if ref not in dead]
            if n.one_of:
                if alive:
                    keep = alive
                else:
                    dropped.extend(n.refs)
                    return None
            elif n.groups:
                dead_at = {k for k, ref in enumerate(n.refs) if ref in dead}
                keep, left, lost = choice_solvers.prune_choices(len(n.refs), n.groups, dead_at)
                dropped.extend(n.refs[k] for k in lost)
            else:
                dropped.extend(ref for ref in n.refs if ref in dead)
                keep = alive
            if not keep:
                return None
            pos = {k: j for j, k in enumerate(keep)}
            return _LComp(
                n.comp,
                [n.slots[k] for k in keep],
                [n.robots[k] for k in keep],
                [(pos[a], pos[b]) for a, b in n.before if a in pos and b in pos],
                n.one_of,
                [[[pos[k] for k in o] for o in grp] for grp in left] if n.groups else [],
            )
        if n.op == "or":
            feasible = [p for p in n.parts if self._feasible(p, dead)]
            candidates = feasible or n.parts
            parts = []
            for p in candidates:
                sub: list[SlotRef] = []
                q = self._prune(p, dead, sub)
                if q is not None:
                    parts.append(q)
                if not feasible:
                    dropped.extend(sub)
            dropped[:] = list(dict.fromkeys(dropped))
            if not parts:
                return None
            return parts[0] if len(parts) == 1 else _LGroup("or", parts, n.node)
        kept = [q for q in (self._prune(p, dead, dropped) for p in n.parts) if q is not None]
        if not kept:
            return None
        if len(kept) == 1:
            return kept[0]
        ok = set().union(*(set(_refs(q)) for q in kept))
        edges = [(a, b) for a, b in n.edges if a in ok and b in ok]
        return _LGroup(n.op, kept, n.node, edges)

    def _feasible(self, n: _LNode, dead: set[SlotRef]) -> bool:
        if isinstance(n, _LComp):
            refs = n.refs
            if n.one_of:
                return any(r not in dead for r in refs)
            if n.groups:
                _, _, lost = choice_solvers.prune_choices(
                    len(refs), n.groups, {k for k, r in enumerate(refs) if r in dead}
                )
                return not lost
            return all(r not in dead for r in refs)
        if n.op == "or":
            return any(self._feasible(p, dead) for p in n.parts)
        return all(self._feasible(p, dead) for p in n.parts)

    # -- solving -----------------------------------------------------------------------------

    def _robots_of(self, n: _LNode) -> dict[SlotRef, list[str]]:
        if isinstance(n, _LComp):
            return dict(zip(n.refs, n.robots, strict=True))
        out: dict[SlotRef, list[str]] = {}
        for p in n.parts:
            out.update(self._robots_of(p))
        return out

    def _evaluate(
        self,
        n: _LNode,
        routes: dict[str, list[SlotRef]],
        entry: dict[str, tuple[str | None, float]] | None = None,
        release: float = 0.0,
    ) -> FlatSolution | None:
        """The timeline of ``routes`` under the precedences of ``n`` (None: infeasible).

        The solution's slot indices count the routes' slots robot by robot, in route order.
        Only the legs the routes drive are looked up, and "all of A before all of B" is one
        barrier, so this is linear in the size of the plan.
        """
        entry = entry or {}
        index: dict[SlotRef, int] = {}
        legs: list[list[tuple[int, float]]] = []
        clocks: list[float] = []
        for r in self.robots:
            at, clock = entry.get(r, (None, 0.0))
            speed = float(self.costs.speed(r))
            out: list[tuple[int, float]] = []
            for ref in routes.get(r, []):
                g = self._goal(ref)
                c = self._rg(r, g) if at is None else self._gg(at, g)
                leg = c / speed
                if math.isinf(leg) and math.isfinite(c):
                    raise CostRangeError(
                        f"robot {r}: cost {c:.3g} at speed {speed:.3g} takes longer than the "
                        "float range holds; scale the costs down or the speeds up"
                    )
                index[ref] = len(index)
                out.append((index[ref], leg))
                at = g
            legs.append(out)
            clocks.append(clock)
        preds: dict[int, list[int]] = {}
        self._timeline_preds(n, index, preds, [len(index)])
        return timeline(legs, preds, clocks, release, self.metric)

    def _timeline_preds(
        self, n: _LNode, index: dict[SlotRef, int], preds: dict[int, list[int]], next_id: list[int]
    ) -> list[int]:
        """Add the precedences of ``n`` among the visits in ``index`` to ``preds`` (barrier
        nodes numbered from ``next_id``); return the visits of ``n``."""
        if isinstance(n, _LComp):
            refs = n.refs
            for a, b in n.before:
                if refs[a] in index and refs[b] in index:
                    preds.setdefault(index[refs[b]], []).append(index[refs[a]])
            return [index[r] for r in refs if r in index]
        out: list[int] = []
        barrier = -1
        for p in n.parts:
            mine = self._timeline_preds(p, index, preds, next_id)
            if n.op == "then" and mine:
                if barrier >= 0:
                    for v in mine:
                        preds.setdefault(v, []).append(barrier)
                barrier = next_id[0]
                next_id[0] += 1
                preds[barrier] = list(mine)
            out.extend(mine)
        for before, after in n.edges:
            if before in index and after in index:
                preds.setdefault(index[after], []).append(index[before])
        return out

    def _cheapest(
        self,
        alternatives: Sequence[_N],
        solve: Callable[[_N], _Sol | None],
        entry: dict[str, tuple[str | None, float]] | None = None,
        release: float = 0.0,
    ) -> _Sol | None:
        """Solve each alternative (the branches of an ``|``) and keep the one whose timeline
        costs least; None when none is feasible.

        Each alternative gets its share of the time left; once the time is up the best so far
        is kept (and the plan is no longer optimal)."""
        best: tuple[float, _Sol] | None = None
        weights = [_weight(a) for a in alternatives]
        rest = sum(weights)
        for alt, w in zip(alternatives, weights, strict=True):
            if best is not None and time.perf_counter() >= self._deadline:
                self._exact = False  # the branches left were never looked at
                break
            with self._share(w, rest):
                s = solve(alt)
            rest -= w
            if s is None:
                continue
            ev = self._evaluate(alt, s.routes, entry, release)
            if ev is not None and (best is None or ev.cost < best[0]):
                best = (ev.cost, s)
        return None if best is None else best[1]

    @contextlib.contextmanager
    def _share(self, weight: int, rest: int) -> Iterator[None]:
        """Within the block the deadline is ``weight / rest`` of the time left (``rest``: the
        weight of this part and of every part still to come after it)."""
        outer = self._deadline
        now = time.perf_counter()
        frac = 1.0 if rest <= weight else weight / rest
        self._deadline = now + max(0.0, outer - now) * frac
        try:
            yield
        finally:
            self._deadline = outer

    def _couples(self, n: _LNode) -> bool:
        """Whether the whole-mission search may run on a part of ``n``."""
        if self.params.mission_search != "whole" or isinstance(n, _LComp):
            return False
        coupled = n.op == "then" or bool(n.edges)
        if coupled or (n.op == "and" and self.metric.alpha > 0 and self.metric.beta > 0):
            return True
        return any(self._couples(p) for p in n.parts)

    @contextlib.contextmanager
    def _reserve(self, share: float) -> Iterator[None]:
        """Within the block the deadline leaves ``share`` of the time left unused."""
        outer = self._deadline
        now = time.perf_counter()
        self._deadline = now + max(0.0, outer - now) * (1.0 - share)
        try:
            yield
        finally:
            self._deadline = outer

    def _solve(self, n: _LNode) -> _Sol | None:
        """Best solution of a live subtree, all its robots entering from where they are."""
        if isinstance(n, _LComp):
            return self._solve_component(n, None)
        if n.op == "or":
            return self._cheapest(n.parts, self._solve)
        separable = (
            n.op == "and" and not n.edges and (self.metric.alpha == 0 or self.metric.beta == 0)
        )
        if separable:
            sols: list[_Sol | None] = []
            weights = [_weight(p) for p in n.parts]
            rest = sum(weights)
            for p, w in zip(n.parts, weights, strict=True):
                with self._share(w, rest):
                    sols.append(self._solve(p))
                rest -= w
                if sols[-1] is None:
                    return None
            routes: dict[str, list[SlotRef]] = {}
            for s in sols:
                assert s is not None
                routes.update(s.routes)
            return _Sol(routes, all(s.optimal for s in sols if s is not None))
        return self._solve_coupled(n)

    def _solve_coupled(self, n: _LGroup) -> _Sol | None:
        """A part whose pieces interact in time: exact search if small, else piece by piece,
        each conditioned on its neighbours, then the whole-mission search."""
        n_slots = len(_refs(n))
        incumbent: _Sol | None = None
        if n_slots <= self.params.exact_slots and _count_choices(n) <= 64:
            key = ("coupled", id(n.node), tuple(_refs(n)))
            sol, complete = self._exact_over_choices(n, key)
            if complete:
                return sol  # the optimum, or None: proved infeasible
            incumbent = sol
        whole = self.params.mission_search == "whole"
        exact_before = self._exact
        with self._reserve(self.params.improve_share if whole else 0.0):
            heur = self._sequential(n, None, 0.0, {} if whole else None)
        self._exact = False
        if whole and heur is not None:
            better, proved = improve.improve(self, n, heur.routes)
            heur = _Sol(better, proved)
            if proved:  # the plan meets a lower bound: optimal, whatever found it
                self._exact = exact_before
                return heur
        if incumbent is None:
            return heur
        if heur is None:
            return incumbent
        a, b = self._evaluate(n, incumbent.routes), self._evaluate(n, heur.routes)
        if a is None:
            return heur
        if b is None:
            return incumbent
        return incumbent if a.cost <= b.cost else heur

    def _exact_over_choices(self, n: _LNode, key: tuple[object, ...]) -> tuple[_Sol | None, bool]:
        """The best solution over every choice of ``n``, and whether the search completed."""
        robots_of = self._robots_of(n)
        problems = []
        for slots, prec in _choices(n):
            p, _goals = self._problem(slots, prec, robots_of)
            problems.append((slots, p))
        fingerprint = b"".join(
            p.start_cost.tobytes() + p.goal_cost.tobytes() + p.speed.tobytes() for _, p in problems
        )
        cached = self._cache.get(key)
        if cached is not None and cached[0] == fingerprint:
            return cached[1], True
        # half the time left: the piecewise search after a cut-off search needs the rest
        deadline = time.perf_counter() + 0.5 * max(0.0, self._deadline - time.perf_counter())
        best: tuple[float, _Sol] | None = None
        timed_out = False
        for slots, p in problems:
            ub = INF if best is None else best[0]
            try:
                fs = solve_exact(p, self.metric, upper_bound=ub, deadline=deadline)
            except SearchTimeout as t:
                fs = t.incumbent
                timed_out = True
            if fs is not None and (best is None or fs.cost < best[0]):
                routes = {
                    self.robots[r]: [slots[s] for s in rt] for r, rt in enumerate(fs.routes) if rt
                }
                best = (fs.cost, _Sol(routes, True))
            if timed_out:
                break
        if best is None:
            return None, not timed_out
        best[1].optimal = not timed_out
        if not timed_out:
            self._cache[key] = (fingerprint, best[1])
        return best[1], not timed_out

    def _sequential(
        self,
        n: _LNode,
        entry: dict[str, tuple[str | None, float]] | None,
        release: float,
        follow: dict[str, list[str]] | None = None,
    ) -> _Sol | None:
        """Solve the pieces one after another, each from the state the previous leaves.

        ``follow`` (``None``: no conditioning) gives, per robot, the goals where its next
        visit after ``n`` may be: each component's routes are conditioned on reaching them
        (tails), and a ``->`` passes each part the first goals of the parts after it.
        """
        entry = dict(entry or {})
        if isinstance(n, _LComp):
            return self._solve_component(n, entry, follow)
        if n.op == "or":
            return self._cheapest(
                n.parts, lambda p: self._sequential(p, entry, release, follow), entry, release
            )
        routes: dict[str, list[SlotRef]] = {}
        weights = [_weight(p) for p in n.parts]
        rest = sum(weights)
        if n.op == "and":
            for p, w in zip(n.parts, weights, strict=True):
                with self._share(w, rest):
                    s = self._sequential(p, entry, release, follow)
                rest -= w
                if s is None:
                    return None
                for r, rt in s.routes.items():
                    routes.setdefault(r, []).extend(rt)
            return _Sol(routes, False)
        follows = self._follows(n.parts, follow)
        for p, w, f in zip(n.parts, weights, follows, strict=True):
            with self._share(w, rest):
                s = self._sequential(p, entry, release, f)
            rest -= w
            if s is None:
                return None
            for r, rt in s.routes.items():
                routes.setdefault(r, []).extend(rt)
            # the part's own timeline from the state the previous parts left (not the whole
            # prefix again: that made a long sequence quadratic)
            ev = self._evaluate(p, s.routes, entry, release)
            if ev is None:
                return None
            release = max(release, ev.makespan)
            for ri, r in enumerate(self.robots):
                if s.routes.get(r):
                    last = s.routes[r][-1]
                    g = self.plannable.components[last[0]].slots[last[1]].goal
                    entry[r] = (g, ev.exit_clock[ri])
        return _Sol(routes, False)

    def _follows(
        self, parts: Sequence[_LNode], outer: dict[str, list[str]] | None
    ) -> list[dict[str, list[str]] | None]:
        """For each part of a ``->``, per robot, the goals where its next visit may be: the
        first goals of the later parts it may visit (up to one it must visit), else what
        follows the ``->`` (``outer``)."""
        if outer is None:
            return [None] * len(parts)
        nxt = {r: list(gs) for r, gs in outer.items()}
        out: list[dict[str, list[str]] | None] = []
        for p in reversed(parts):
            out.append({r: list(gs) for r, gs in nxt.items()})
            for r in _robots(p):
                gs = [self._goal(ref) for ref in _firsts(p, r)]
                if not _mandatory(p, r):
                    gs += nxt.get(r, [])
                nxt[r] = list(dict.fromkeys(gs))[:FOLLOW_GOALS]
        out.reverse()
        return out

    def _tails(
        self,
        c: _LComp,
        entry: dict[str, tuple[str | None, float]],
        follow: dict[str, list[str]],
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Tails of ``c`` (slot-indexed) toward each robot's next goals: the cost from each
        slot's goal to the nearest of them, and from the robot's entry for a robot left idle
        here. Robots that take no part in ``c`` get none (they are constants of ``c``)."""
        involved = {r for rs in c.robots for r in rs}
        goals = [self._goal(ref) for ref in c.refs]
        tail = np.zeros((len(self.robots), len(goals)))
        idle = np.zeros(len(self.robots))
        rows: dict[tuple[str, ...], np.ndarray] = {}
        found = False
        for ri, r in enumerate(self.robots):
            gs = follow.get(r)
            if r not in involved or not gs:
                continue
            found = True
            key = tuple(gs)
            if key not in rows:
                rows[key] = np.array([min(self._gg(g, h) for h in gs) for g in goals])
            tail[ri] = rows[key]
            at = entry.get(r, (None, 0.0))[0]
            idle[ri] = min(self._rg(r, h) if at is None else self._gg(at, h) for h in gs)
        return (tail, idle) if found else None

    def _solve_component(
        self,
        c: _LComp,
        entry: dict[str, tuple[str | None, float]] | None,
        follow: dict[str, list[str]] | None = None,
    ) -> _Sol | None:
        robots_of = dict(zip(c.refs, c.robots, strict=True))
        refs = c.refs
        prec = [(refs[a], refs[b]) for a, b in c.before]
        if c.one_of:
            singles = [_LComp(c.comp, [ref[1]], [robots_of[ref]], []) for ref in refs]
            return self._cheapest(singles, lambda q: self._solve_component(q, entry, follow), entry)
        p, _ = self._problem(refs, prec, robots_of, entry, isolate=follow is not None)
        tails = self._tails(c, entry or {}, follow) if follow else None
        fingerprint = p.start_cost.tobytes() + p.goal_cost.tobytes() + p.speed.tobytes()
        fingerprint += np.asarray(p.entry_clock).tobytes()
        if tails is not None:
            fingerprint += tails[0].tobytes() + tails[1].tobytes()
        # one cache entry per component: after a goal is reached or a robot fails, the old
        # solution (restricted to the slots left) warm-starts the new search
        key = ("comp", c.comp.id, c.one_of)
        fingerprint += repr((refs, c.robots, c.groups)).encode()
        cached = self._cache.get(key)
        if cached is not None and cached[0] == fingerprint:
            if not cached[1].optimal:
                self._exact = False
            return cached[1]
        warm = None
        if cached is not None:
            idx = {s: k for k, s in enumerate(refs)}
            warm = [[idx[s] for s in cached[1].routes.get(r, []) if s in idx] for r in self.robots]
        # its share of the time left (a heuristic needs a positive limit; past the deadline
        # it only builds and polishes its first solution)
        remaining = max(1e-6, self._deadline - time.perf_counter())
        budget = (
            remaining
            if warm is None
            else min(remaining, self.params.replan_share * self.params.time_limit)
        )
        # a warm start (a replan) stops after a short patience, a fresh search by the rule
        stop = self.params.stopping if warm is None else None
        sol = self._run_component(c, p, budget, warm, tails, stop)
        if sol is None:
            return None
        self._cache[key] = (fingerprint, sol)
        return sol

    def _run_component(
        self,
        c: _LComp,
        p: FlatProblem,
        budget: float,
        warm: list[list[int]] | None,
        tails: tuple[np.ndarray, np.ndarray] | None,
        stop: StoppingRule | None,
        seed: int | None = None,
    ) -> _Sol | None:
        """Solve component ``c`` as the flat problem ``p`` (slot-indexed like ``c.refs``)."""
        res = comp_solvers.solve(
            p,
            self.metric,
            time_limit=budget,
            seed=self.params.seed if seed is None else seed,
            warm_start=warm,
            calibration=self._calibration,
            groups=c.groups or None,
            tail=None if tails is None else tails[0],
            tail_idle=None if tails is None else tails[1],
            stop=stop,
        )
        if res is None:
            return None
        routes_idx, optimal = res
        refs = c.refs
        routes = {self.robots[r]: [refs[s] for s in rt] for r, rt in enumerate(routes_idx) if rt}
        if not optimal:
            self._exact = False
        return _Sol(routes, optimal)

    # -- the public life cycle ---------------------------------------------------------------

    def plan(self) -> Plan:
        """Plan the rest of the mission from the robots' current positions.

        The whole call takes about ``params.time_limit`` at most (each part gets a share of
        the time left), plus, on a process's first plan that needs them, the time to compile
        or load the kernels and, with ``calibration="machine"``, to measure this machine.
        """
        self._calibration = get_calibration(self.params.calibration)
        t0 = time.perf_counter()
        live = self._live(self.plannable.root)
        if live is not None and not self._warm and _needs_kernels(live):
            mtsp.warmup()  # numba compiles or loads the kernels: not plan time
            self._warm = True
            t0 = time.perf_counter()
        if live is not None and not self._warm_whole and self._couples(live):
            whole.warmup()  # the whole-mission search's kernels, likewise
            self._warm_whole = True
            t0 = time.perf_counter()
        self._deadline = t0 + self.params.time_limit
        self._exact = True
        if live is None:
            self._last = Plan({r: [] for r in self.robots}, {r: [] for r in self.robots},
                              0.0, 0.0, 0.0, True, (), time.perf_counter() - t0)  # fmt: skip
            return self._last
        dead = self._dead(live)
        dropped: list[SlotRef] = []
        pruned = self._prune(live, dead, dropped) if dead else live
        unreachable = tuple(self._unreachable(ref) for ref in dropped)
        sol = self._solve(pruned) if pruned is not None else _Sol({}, True)
        ev = None
        if sol is not None and pruned is not None:
            ev = self._evaluate(pruned, sol.routes)
        if sol is None or (pruned is not None and ev is None):
            # nothing feasible even among reachable slots (e.g. goals cut off from each other)
            refs = _refs(live)
            unreachable = tuple(self._unreachable(r, "no feasible execution") for r in refs)
            sol, ev = _Sol({}, True), None
        routes = {r: [] for r in self.robots}  # type: dict[str, list[str]]
        times = {r: [] for r in self.robots}  # type: dict[str, list[float]]
        slots = {r: list(sol.routes.get(r, [])) for r in self.robots}
        k = 0  # slot index in the evaluation: robot by robot, in route order
        for r in self.robots:
            for s in slots[r]:
                routes[r].append(self._goal(s))
                if ev is not None:
                    times[r].append(ev.completion[k])
                k += 1
        makespan = ev.makespan if ev is not None else 0.0
        travel = ev.travel if ev is not None else 0.0
        cost: float | None = ev.cost if ev is not None else 0.0
        if unreachable:
            cost = None
        self._last = Plan(
            routes=routes,
            times=times,
            cost=cost,
            makespan=makespan,
            travel=travel,
            optimal=self._exact and sol.optimal,
            unreachable=unreachable,
            plan_seconds=time.perf_counter() - t0,
            slots=slots,
        )
        return self._last

    def replan(self) -> Plan:
        """Plan again with the current costs (cached components are reused where unchanged)."""
        self.update_costs()
        return self.plan()

    @property
    def last_plan(self) -> Plan | None:
        """The most recent plan, if any."""
        return self._last

    @property
    def finished(self) -> bool:
        """True when nothing of the mission is left to do."""
        return self._live(self.plannable.root) is None

    def assignments(self) -> dict[str, str | None]:
        """Each robot's next goal in the current plan (None: nothing to do)."""
        if self._last is None:
            self.plan()
        assert self._last is not None
        return {r: (None if r in self.failed else g) for r, g in self._last.next_goals().items()}

    def _clause(self, ref: SlotRef) -> str:
        return self.plannable.components[ref[0]].text()

    def _unreachable(self, ref: SlotRef, reason: str = "unreachable") -> Unreachable:
        g = self.plannable.components[ref[0]].slots[ref[1]].goal
        comp = self.plannable.components[ref[0]]
        rs = [r for r in comp.slots[ref[1]].robots if r not in self.failed]
        if not rs:
            reason = "no robot left"
        return Unreachable(g, self._clause(ref), reason)

    def unreachable_events(self, plan: Plan) -> list[Event]:
        """Events for visits newly unreachable, or reachable again, since the last call."""
        now = set(plan.unreachable)
        events = [
            Event(EventKind.UNREACHABLE, u.to_dict())
            for u in plan.unreachable
            if u not in self._reported
        ]
        events += [Event(EventKind.REACHABLE_AGAIN, u.to_dict()) for u in self._reported - now]
        self._reported = now
        return events

    def goal_reached(self, robot: str, goal: str, time_: float | None = None) -> list[Event]:
        """``robot`` stands on ``goal``: mark the visit done (if it may complete now).

        The visit is the first slot of the robot's current route with that goal, else any
        pending slot of that goal open to the robot. Returns the events (``goal_reached``, or
        ``waiting`` when the visit must wait for others to complete first).
        """
        if self._last is None:
            self.plan()
        assert self._last is not None
        cands = [s for s in self._last.slots.get(robot, []) if self._goal(s) == goal]
        live = self._live(self.plannable.root)
        if not cands and live is not None:
            cands = [
                s
                for s, rs in self._robots_of(live).items()
                if self._goal(s) == goal and robot in rs
            ]
        for ref in cands:
            if ref in self.done:
                continue
            if not self._can_complete(ref):
                return [Event(EventKind.WAITING, {"robot": robot, "goal": goal, "time": time_})]
            self.done[ref] = (robot, time_)
            for por, k in self._or_path[ref[0]]:
                self._committed.setdefault(id(por), k)
            events = [Event(EventKind.GOAL_REACHED, {"robot": robot, "goal": goal, "time": time_})]
            if self.finished:
                events.append(Event(EventKind.MISSION_COMPLETE, {"time": time_}))
            return events
        return []

    def _goal(self, ref: SlotRef) -> str:
        return self.plannable.components[ref[0]].slots[ref[1]].goal

    def robot_failed(self, robot: str, time_: float | None = None) -> list[Event]:
        """``robot`` is out: its unfinished visits go to the others (the next plan says how)."""
        if robot in self.failed:
            return []
        taken = list(self._last.routes.get(robot, [])) if self._last else []
        self.failed.add(robot)
        self._cache.clear()
        self._whole.clear()
        return [Event(EventKind.ROBOT_FAILED, {"robot": robot, "time": time_, "unfinished": taken})]
