"""A coupled part of a mission improved as a whole, within its time.

The planner first plans a coupled part (a ``->`` chain, an ``&`` with edges, a weighted ``&``)
piece by piece, each component conditioned on what precedes it (its robots' entry positions and
clocks) and on what follows (tails toward the robots' next goals). :func:`improve` then spends
the part's remaining time on the whole of it, in rounds:

1. **components against their neighbours** — each component of two or more slots is solved
   again, warm-started from its current routes, with each robot's entry taken from the visit
   before its segment (position and completion time on the current timeline) and its tail from
   the visit after it (the cost from each possible end goal into the robot's next visit, and
   from its entry for a robot left idle there); the new segments are spliced in and kept when
   the whole timeline improves;
2. **the whole-mission local search** (:class:`~grammps.planner.whole.WholeSearch`) over the
   flat execution: visits change robot, part and position across component boundaries; then
   **choice switches** (another branch of an ``|``, another goal of a choice of goal, another
   option of a choice group), each inserted and polished, kept when better;
3. when a round brought nothing, **ruin and recreate** over the flat execution for a share of
   the time left.

The rounds stop at the deadline, or when the planner's stopping rule says more will not pay
(measured on the whole part's best: seconds since it last improved against the time this phase
was given). A replan that starts from the previous plan of the part (warm start) runs its
rounds on a short budget and stops at the first round that brings nothing. The energy is the
spec's timeline; the planner evaluates the routes returned once more with its own timeline.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np

from grammps.mission.plannable import SlotRef
from grammps.planner import live
from grammps.planner.live import LComp, LGroup, LNode
from grammps.planner.mtsp import BOUND_GOALS, BOUND_TOL
from grammps.planner.stop import StoppingRule
from grammps.planner.whole import WholeModel, WholeSearch

if TYPE_CHECKING:
    from grammps.planner.search import Search

__all__ = ["LEG_BUDGET", "MAX_GOALS", "improve"]

#: Most goal-to-goal costs the whole-mission search fetches beyond those of the components
#: (legs between parts); past it, moves that would drive an unfetched leg are not made.
LEG_BUDGET = 250_000

#: Coupled parts with more distinct goals (or visits) than this skip the whole-mission search.
MAX_GOALS = 1500

#: Choice switches tried per round at most.
SWITCHES = 200

Routes = dict[str, list[SlotRef]]


def improve(host: Search, n: LGroup, routes: Routes) -> tuple[Routes, bool]:
    """Improve the plan ``routes`` of the coupled part ``n`` until ``host``'s deadline.

    Returns the best routes found (``routes`` itself when nothing beat it, or when the part is
    too large for the whole-mission search) and whether they are proved optimal (their
    makespan meets :meth:`_Whole.lower_bound`), and remembers them as the warm start of the
    part's next plan.
    """
    whole = _Whole(host, n)
    if whole.skip:
        return routes, False
    now = time.perf_counter()
    deadline = host.deadline
    start = whole.load(routes)
    warm_mode = False
    prev = host.cache.parts.get(id(n.node))
    if prev is not None:
        e_prev = whole.load_previous(prev)
        if e_prev is not None:
            warm_mode = True
            deadline = min(deadline, now + host.params.replan_share * host.params.time_limit)
            if e_prev < start:
                start = e_prev
            else:
                whole.load(routes)
    if not math.isfinite(start):
        return routes, False
    best, proved = whole.run(deadline, warm_mode)
    host.cache.parts[id(n.node)] = best
    return best, proved


class _Whole:
    """The flat execution of one coupled part and the rounds that improve it."""

    def __init__(self, host: Search, n: LGroup) -> None:
        self.host = host
        self.n = n
        self.leaves = list(live.leaves(n))
        self.refs = [ref for c in self.leaves for ref in c.refs]
        self.index = {ref: k for k, ref in enumerate(self.refs)}
        self.leaf_of = [k for k, c in enumerate(self.leaves) for _ in c.refs]
        self.robots = host.robots
        self.rix = {r: i for i, r in enumerate(self.robots)}
        goals = list(dict.fromkeys(host.progress.goal(ref) for ref in self.refs))
        self.goals = goals
        self.gi = {g: k for k, g in enumerate(goals)}
        self.skip = max(len(goals), len(self.refs)) > MAX_GOALS
        if self.skip:
            return
        V, m = len(self.refs), len(self.robots)
        self.vgoal = np.array([self.gi[host.progress.goal(ref)] for ref in self.refs], np.int64)
        el = np.zeros((V, m), bool)
        for c in self.leaves:
            for ref, rs in zip(c.refs, c.robots, strict=True):
                for r in rs:
                    el[self.index[ref], self.rix[r]] = True
        self.eligible = el
        self.preds: list[list[int]] = [[] for _ in range(V)]
        self._walk(n)
        self.succs: list[list[int]] = [[] for _ in self.preds]
        for x, ps in enumerate(self.preds):
            for y in ps:
                self.succs[y].append(x)
        self.paths: list[tuple[tuple[int, str, int], ...]] = []
        self._paths(n, ())
        self.G = np.full((len(goals), len(goals)), np.nan)
        np.fill_diagonal(self.G, 0.0)
        self.SC = np.full((m, len(goals)), np.nan)
        self._fetch()
        model = WholeModel(
            goal_cost=self.G,
            start_cost=self.SC,
            visit_goal=self.vgoal,
            eligible=el,
            preds=self.preds,
            speed=np.array([float(host.memo.costs.speed(r)) for r in self.robots]),
            entry_clock=np.zeros(m),
        )
        self.search = WholeSearch(model, host.metric, host.params.whole, seed=host.params.seed)
        self._anc: dict[int, tuple[set[int], set[int]]] = {}
        self.rng = random.Random(host.params.seed)

    # -- the model ---------------------------------------------------------------------------

    def _walk(self, x: LNode) -> list[int]:
        """Precedences of ``x`` over all its candidate visits; returns them. A ``->`` step is a
        barrier node after its part's visits and the previous barrier."""
        if isinstance(x, LComp):
            ks = [self.index[ref] for ref in x.refs]
            for a, b in x.before:
                self.preds[ks[b]].append(ks[a])
            return ks
        out: list[int] = []
        barrier = -1
        for p in x.parts:
            mine = self._walk(p)
            if x.op == "then":
                if barrier >= 0:
                    for v in mine:
                        self.preds[v].append(barrier)
                self.preds.append([*mine, barrier] if barrier >= 0 else list(mine))
                barrier = len(self.preds) - 1
            out.extend(mine)
        for before, after in x.edges:
            if before in self.index and after in self.index:
                self.preds[self.index[after]].append(self.index[before])
        return out

    def _paths(self, x: LNode, path: tuple[tuple[int, str, int], ...]) -> None:
        if isinstance(x, LComp):
            self.paths.append(path)
            return
        for k, p in enumerate(x.parts):
            self._paths(p, (*path, (id(x), x.op, k)))

    def _relation(self, i: int, j: int) -> str:
        """How leaves ``i < j`` relate: ``before`` (a ``->`` orders them), ``or``
        (alternatives) or ``and``."""
        for a, b in zip(self.paths[i], self.paths[j], strict=False):
            if a != b:
                if a[1] == "then":
                    return "before" if a[2] < b[2] else "after"
                return a[1]
        return "and"

    def _fetch(self) -> None:
        """Fetch the costs a feasible route may drive: within each component, from each robot
        to the goals it may visit, and between components a robot may visit one after the
        other (no component it must visit between them), nearest parts first."""
        host = self.host
        gi = self.gi
        for c in self.leaves:
            gs = list(dict.fromkeys(host.progress.goal(ref) for ref in c.refs))
            for a in gs:
                for b in gs:
                    if a != b:
                        self.G[gi[a], gi[b]] = host.memo.gg(a, b)
        for x in range(len(self.refs)):
            g = int(self.vgoal[x])
            for ri in np.flatnonzero(self.eligible[x]).tolist():
                if math.isnan(self.SC[ri, g]):
                    self.SC[ri, g] = host.memo.rg(self.robots[ri], self.goals[g])
        under_or = [any(op == "or" for _, op, _ in p) for p in self.paths]
        per_robot: dict[int, list[int]] = {}
        for k, c in enumerate(self.leaves):
            for name in {r for rs in c.robots for r in rs}:
                per_robot.setdefault(self.rix[name], []).append(k)
        pairs: set[tuple[int, int]] = set()
        for ri, ks in per_robot.items():
            name = self.robots[ri]
            must = [
                k for k in ks if not under_or[k] and live.mandatory(self.leaves[k], name)
            ]  # fmt: skip
            for a_pos, i in enumerate(ks):
                for j in ks[a_pos + 1 :]:
                    rel = self._relation(i, j)
                    if rel == "or":
                        continue
                    if rel == "before" and any(
                        self._relation(i, q) == "before" and self._relation(q, j) == "before"
                        for q in must
                        if i < q < j
                    ):
                        break
                    pairs.add((i, j))
                    if rel != "before":
                        pairs.add((j, i))
        fetched = 0
        self.complete = True
        # at most a quarter of the time left on fetching (the provider may be slow)
        stop_at = time.perf_counter() + 0.25 * max(0.0, host.deadline - time.perf_counter())
        for i, j in sorted(pairs, key=lambda p: (abs(p[1] - p[0]), p)):
            ga = list(dict.fromkeys(host.progress.goal(ref) for ref in self.leaves[i].refs))
            gb = list(dict.fromkeys(host.progress.goal(ref) for ref in self.leaves[j].refs))
            if fetched + len(ga) * len(gb) > LEG_BUDGET or time.perf_counter() > stop_at:
                self.complete = False  # some legs a route may drive stay unknown
                continue
            fetched += len(ga) * len(gb)
            for a in ga:
                for b in gb:
                    if a != b and math.isnan(self.G[gi[a], gi[b]]):
                        self.G[gi[a], gi[b]] = host.memo.gg(a, b)

    def _legs_of(self, routes: Sequence[Sequence[int]]) -> None:
        """Make sure the legs the routes drive are known."""
        for r, rt in enumerate(routes):
            prev = -1
            for x in rt:
                g = int(self.vgoal[x])
                if prev < 0:
                    if math.isnan(self.SC[r, g]):
                        self.SC[r, g] = self.host.memo.rg(self.robots[r], self.goals[g])
                else:
                    h = int(self.vgoal[prev])
                    if math.isnan(self.G[h, g]):
                        self.G[h, g] = self.host.memo.gg(self.goals[h], self.goals[g])
                prev = x

    # -- states ------------------------------------------------------------------------------

    def _visits(self, routes: Routes) -> list[list[int]]:
        return [[self.index[ref] for ref in routes.get(r, [])] for r in self.robots]

    def routes_of(self, visits: Sequence[Sequence[int]]) -> Routes:
        """Visit routes back to slot references (robots with a route only)."""
        return {self.robots[r]: [self.refs[x] for x in rt] for r, rt in enumerate(visits) if rt}

    def load(self, routes: Routes) -> float:
        """Make ``routes`` the search's state; returns its energy."""
        visits = self._visits(routes)
        self._legs_of(visits)
        return self.search.set_routes(visits)

    def load_previous(self, prev: Routes) -> float | None:
        """The previous plan of this part, restricted to what is left of it, as the state, if
        it is still a complete choice of the part (else None and the state is unchanged)."""
        keep = {
            r: [ref for ref in rt if ref in self.index]
            for r, rt in prev.items()
            if r in self.rix and r not in self.host.progress.failed
        }
        chosen = {ref for rt in keep.values() for ref in rt}
        if not live.complete(self.n, chosen):
            return None
        before = self.search.routes()
        e = self.load(keep)
        if not math.isfinite(e):
            self.search.set_routes(before)
            return None
        return e

    # -- the rounds --------------------------------------------------------------------------

    def run(self, deadline: float, warm: bool) -> tuple[Routes, bool]:
        """Improve the current state in rounds until the deadline, the stopping rule or a
        plan at the lower bound; returns the best routes and whether they meet the bound."""
        host = self.host
        s = self.search
        rule = host.params.stopping
        tol = 1e-12
        best = s.routes()
        best_e, best_c = s.energy, s.cost
        lb = self.lower_bound()
        proved = False
        start = time.perf_counter()
        budget = max(deadline - start, 1e-9)
        improved_at = start
        improved_round = 0  # the round whose result was last an improvement
        resolvable = [
            k for k, c in enumerate(self.leaves) if not c.one_of and len(c.refs) >= 2
        ]  # fmt: skip
        rnd = 0

        def better() -> bool:
            # by the cost first, then the energy (the cost plus its min-max tie-break)
            c, e = s.cost, s.energy
            if c < best_c - tol * (1.0 + abs(best_c)):
                return True
            return c <= best_c + tol * (1.0 + abs(best_c)) and e < best_e - tol * (1 + abs(best_e))

        while True:
            if s.set_routes(best) < math.inf and s.cost <= lb * (1.0 + BOUND_TOL):
                proved = True  # the makespan meets the bound: nothing better exists
                break
            now = time.perf_counter()
            if now >= deadline:
                break
            if rule is not None and rule.should_stop(
                now - start,
                now - improved_at,
                budget,
                iterations=rnd,
                stalled_iterations=rnd - improved_round,
            ):
                break
            gained = False
            # 1. each component again, against its neighbours' current choices
            weights = [len(self.leaves[k].refs) for k in resolvable]
            rest = sum(weights)
            for k, w in zip(resolvable, weights, strict=True):
                left = deadline - time.perf_counter()
                if left <= 0:
                    break
                part = 0.5 * left * w / max(rest, 1)
                rest -= w
                new = self._resolve(k, part, host.params.seed + rnd, None if warm else rule)
                if new is None:
                    continue
                self._legs_of(new)
                s.set_routes(new)
                if better():
                    best, best_e, best_c = s.routes(), s.energy, s.cost
                    gained = True
                    improved_at = time.perf_counter()
                else:
                    s.set_routes(best)
            # 2. the whole-mission local search, then choice switches, then the cost alone
            if time.perf_counter() < deadline:
                s.local_search()
                for off, on in self._alternatives():
                    if time.perf_counter() >= deadline:
                        break
                    if s.switch(off, on):
                        s.local_search()
                s.polish()
                if better():
                    best, best_e, best_c = s.routes(), s.energy, s.cost
                    gained = True
                    improved_at = time.perf_counter()
                else:
                    s.set_routes(best)
            if warm and not gained:
                break
            # 3. ruin and recreate over the flat execution when nothing else moved
            left = deadline - time.perf_counter()
            if not gained and left > 0:
                s.iterate(0.25 * left)
                s.local_search()
                s.polish()
                if better():
                    best, best_e, best_c = s.routes(), s.energy, s.cost
                    improved_at = time.perf_counter()
                    gained = True
                s.set_routes(best)
            rnd += 1
            if gained:
                improved_round = rnd
        s.set_routes(best)
        return self.routes_of(best), proved

    def lower_bound(self) -> float:
        """A lower bound on the part's cost under a pure min-max metric (``-inf`` otherwise,
        or when some leg a route could drive was not fetched, or beyond ``BOUND_GOALS``).

        Each visit outside every choice is made by one of its robots, which gets there no
        earlier than its entry clock plus the shortest path (over the fetched legs, all the
        legs a route may drive) from its entry, and then still has to reach every visit only it
        may make that must follow (a home, a rally): the bound is the latest of these.
        """
        metric = self.host.metric
        K, V = len(self.goals), len(self.refs)
        if metric.beta != 0 or metric.alpha <= 0 or not self.complete or K > BOUND_GOALS:
            return -math.inf
        G = np.where(np.isnan(self.G), np.inf, self.G)
        for k in range(K):
            np.minimum(G, G[:, k : k + 1] + G[k : k + 1, :], out=G)
        SC = np.where(np.isnan(self.SC), np.inf, self.SC)
        reach = (SC[:, :, None] + G[None, :, :]).min(axis=1)
        speed = self.search.model.speed
        t0 = self.search.model.entry_clock
        plain = self._plain()
        after = np.zeros((V, len(self.robots)))
        for w in plain:
            rs = np.flatnonzero(self.eligible[w])
            if len(rs) != 1:
                continue
            r, gw = int(rs[0]), int(self.vgoal[w])
            for v in self._before(w):
                after[v, r] = max(after[v, r], G[int(self.vgoal[v]), gw])
        lb = 0.0
        for v in plain:
            g = int(self.vgoal[v])
            rs = np.flatnonzero(self.eligible[v])
            lb = max(lb, float(np.min(t0[rs] + (reach[rs, g] + after[v, rs]) / speed[rs])))
        return metric.alpha * lb if math.isfinite(lb) else -math.inf

    def _plain(self) -> list[int]:
        """Visits that every choice of the part makes."""
        out: list[int] = []
        under_or = [any(op == "or" for _, op, _ in p) for p in self.paths]
        for k, c in enumerate(self.leaves):
            if under_or[k] or c.one_of:
                continue
            grouped = {q for grp in c.groups for opt in grp for q in opt}
            out.extend(self.index[ref] for q, ref in enumerate(c.refs) if q not in grouped)
        return out

    def _before(self, w: int) -> set[int]:
        """The visits that must complete before visit ``w``."""
        V = len(self.refs)
        seen: set[int] = set()
        todo = list(self.preds[w])
        while todo:
            y = todo.pop()
            if y not in seen:
                seen.add(y)
                todo.extend(self.preds[y])
        return {y for y in seen if y < V}

    def _ancestry(self, k: int) -> tuple[set[int], set[int]]:
        """Visits that must complete before some visit of leaf ``k``, and after."""
        if k not in self._anc:
            V = len(self.refs)
            mine = [self.index[ref] for ref in self.leaves[k].refs]
            sets = []
            for nbrs in (self.preds, self.succs):
                seen: set[int] = set()
                todo = [y for x in mine for y in nbrs[x]]
                while todo:
                    y = todo.pop()
                    if y in seen:
                        continue
                    seen.add(y)
                    todo.extend(nbrs[y])
                sets.append({y for y in seen if y < V} - set(mine))
            self._anc[k] = (sets[0], sets[1])
        return self._anc[k]

    def _resolve(
        self, k: int, budget: float, seed: int, stop: StoppingRule | None
    ) -> list[list[int]] | None:
        """Leaf ``k`` solved again between its neighbours' current choices (spliced into the
        current routes), or None when its visits are not one segment per robot."""
        host = self.host
        c = self.leaves[k]
        s = self.search
        routes = s.routes()
        comp = s.completion()
        mine = {self.index[ref]: q for q, ref in enumerate(c.refs)}
        anc, desc = self._ancestry(k)
        involved = {r for rs in c.robots for r in rs}
        entry: dict[str, tuple[str | None, float]] = {}
        nxt: dict[str, str] = {}
        cuts: dict[int, tuple[int, int]] = {}
        warm: list[list[int]] = [[] for _ in self.robots]
        for r, rt in enumerate(routes):
            name = self.robots[r]
            at = [t for t, x in enumerate(rt) if x in mine]
            if at:
                if at[-1] - at[0] + 1 != len(at):
                    return None  # interleaved with other visits: not a segment
                a, b = at[0], at[-1] + 1
            elif name in involved:
                a = b = 1 + max((t for t, x in enumerate(rt) if x in anc), default=-1)
                if any(x in desc for x in rt[:a]):
                    return None
            else:
                continue
            cuts[r] = (a, b)
            warm[r] = [mine[x] for x in rt[a:b]]
            if a > 0:
                entry[name] = (self.goals[int(self.vgoal[rt[a - 1]])], float(comp[rt[a - 1]]))
            if b < len(rt):
                nxt[name] = self.goals[int(self.vgoal[rt[b]])]
        refs = c.refs
        robots_of = dict(zip(refs, c.robots, strict=True))
        prec = [(refs[a], refs[b]) for a, b in c.before]
        release = self._release(mine, comp)
        p, _ = host.memo.problem(refs, prec, robots_of, entry, release=release, isolate=True)
        tails = None
        if nxt:
            goals = [host.progress.goal(ref) for ref in refs]
            tail = np.zeros((len(self.robots), len(refs)))
            idle = np.zeros(len(self.robots))
            for name, g in nxt.items():
                ri = self.rix[name]
                tail[ri] = [host.memo.gg(h, g) for h in goals]
                at_ = entry.get(name, (None, 0.0))[0]
                idle[ri] = host.memo.rg(name, g) if at_ is None else host.memo.gg(at_, g)
            tails = (tail, idle)
        sol = host.run_component(c, p, max(budget, 1e-4), warm, tails, stop, seed)
        if sol is None:
            return None
        out = [list(rt) for rt in routes]
        for r, (a, b) in cuts.items():
            seg = [self.index[ref] for ref in sol.routes.get(self.robots[r], [])]
            out[r] = routes[r][:a] + seg + routes[r][b:]
        return out

    def _release(self, mine: dict[int, int], comp: np.ndarray) -> float:
        """The earliest time every visit in ``mine`` may complete by what precedes it outside
        (a ``->`` step before, an edge), on the current timeline ``comp``: the least over the
        visits of their latest outside predecessor (a barrier completes with its last)."""
        V = len(self.refs)
        memo: dict[int, float] = {}

        def done(y: int) -> float:
            if y < V:
                c = float(comp[y])
                return 0.0 if math.isnan(c) else c
            if y not in memo:
                memo[y] = max((done(q) for q in self.preds[y]), default=0.0)
            return memo[y]

        out = math.inf
        for x in mine:
            out = min(out, max((done(y) for y in self.preds[x] if y not in mine), default=0.0))
        return 0.0 if math.isinf(out) else out

    def _alternatives(self) -> Iterator[tuple[list[int], list[int]]]:
        """Other choices to try: ``(visits off, visits on)``, in random order."""
        act = {x for rt in self.search.routes() for x in rt}
        alts: list[tuple[list[int], list[int]]] = []
        self._choice_alts(self.n, act, alts)
        self.rng.shuffle(alts)
        yield from alts[:SWITCHES]

    def _choice_alts(self, x: LNode, act: set[int], out: list[tuple[list[int], list[int]]]) -> None:
        if isinstance(x, LComp):
            ks = [self.index[ref] for ref in x.refs]
            if x.one_of:
                on = [v for v in ks if v in act]
                if len(on) == 1:
                    out.extend((on, [v]) for v in ks if v not in act)
                return
            for grp in x.groups:
                opts = [[ks[q] for q in opt] for opt in grp]
                cur = [o for o in opts if any(v in act for v in o)]
                if len(cur) == 1:
                    out.extend((cur[0], o) for o in opts if o is not cur[0])
            return
        parts = x.parts
        if x.op == "or":
            branches = [_all_visits(self, p) for p in x.parts]
            chosen = [k for k, b in enumerate(branches) if any(v in act for v in b)]
            if len(chosen) != 1:
                return
            off = [v for v in branches[chosen[0]] if v in act]
            for k, p in enumerate(x.parts):
                if k != chosen[0]:
                    out.append((off, _default_visits(self, p)))
            parts = [x.parts[chosen[0]]]  # the choices inside the branch taken
        for p in parts:
            self._choice_alts(p, act, out)


def _all_visits(w: _Whole, x: LNode) -> list[int]:
    return [w.index[ref] for c in live.leaves(x) for ref in c.refs]


def _default_visits(w: _Whole, x: LNode) -> list[int]:
    """The visits of a first choice of ``x`` (first branch, goal, option)."""
    if isinstance(x, LComp):
        ks = [w.index[ref] for ref in x.refs]
        if x.one_of:
            return ks[:1]
        grouped = {q for grp in x.groups for opt in grp for q in opt}
        first = {q for grp in x.groups for q in grp[0]}
        return [v for q, v in enumerate(ks) if q not in grouped or q in first]
    if x.op == "or":
        return _default_visits(w, x.parts[0])
    return [v for p in x.parts for v in _default_visits(w, p)]
