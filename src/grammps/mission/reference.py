"""The reference semantics of missions: brute force over every execution.

This module is the oracle that the planners are tested against. It is written to be obviously
correct, not fast: it enumerates every choice of the ``|`` branches, every route (order of its
own visits) of every robot, and evaluates the spec's timeline for each.

Meaning (``../spec/mission-language.md``):

* a mission reduces to a tree of ``&``, ``|``, ``->`` over atomic visits ``r(g)``;
* an execution picks one branch of every ``|`` it reaches and gives each robot a route;
* ``A -> B``: every visit of B completes after every visit of A;
* timeline: robots start at t = 0 and drive leg by leg (leg time = cost / speed); a visit
  completes at ``max(arrival, latest completion of the visits that must precede it)``; the robot
  leaves when the visit completes; a cycle of waits is infeasible;
* ``minmax`` is the latest completion, ``sum`` the total travel time (waits excluded).

The same oracle evaluates a compiled :class:`~grammps.mission.plannable.Plannable` form, so the
compiler can be checked to preserve the optimum, and it evaluates the cost of a given plan.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then
from grammps.mission.costs import TableCosts as TableCosts  # its old home (one release)
from grammps.mission.metric import INF, Metric, TravelCosts
from grammps.mission.plannable import Component, PAnd, Plannable, PNode, POr, PThen
from grammps.mission.reduce import reduce_mission

__all__ = [
    "Execution",
    "VisitNet",
    "evaluate_routes",
    "executions",
    "optimum",
]


@dataclass(frozen=True)
class VisitNet:
    """A tree of ``and``/``or``/``then`` nodes over visit leaves, plus precedence edges.

    Node ``i`` has ``kinds[i]`` in ``{"visit", "and", "or", "then"}``; a visit node has
    ``robot[i]`` and ``goal[i]``. ``edges`` are ``(a, b)`` pairs of nodes: every chosen visit
    under ``a`` completes before every chosen visit under ``b``.
    """

    kinds: tuple[str, ...]
    children: tuple[tuple[int, ...], ...]
    robot: tuple[str | None, ...]
    goal: tuple[str | None, ...]
    edges: tuple[tuple[int, int], ...]
    root: int

    @classmethod
    def from_mission(cls, mission: Mission) -> VisitNet:
        """The net of a mission (after the spec's reduction)."""
        b = _NetBuilder()
        root = b.add_expr(reduce_mission(mission))
        return b.build(root)

    @classmethod
    def from_plannable(cls, plannable: Plannable) -> VisitNet:
        """The net of a compiled mission: components expanded into their visits."""
        b = _NetBuilder()
        root = b.add_pnode(plannable.root)
        return b.build(root)

    def leaves(self, node: int) -> list[int]:
        """The visit nodes under ``node``."""
        if self.kinds[node] == "visit":
            return [node]
        return [v for c in self.children[node] for v in self.leaves(c)]


class _NetBuilder:
    def __init__(self) -> None:
        self.kinds: list[str] = []
        self.children: list[tuple[int, ...]] = []
        self.robot: list[str | None] = []
        self.goal: list[str | None] = []
        self.edges: list[tuple[int, int]] = []
        self.slot_node: dict[tuple[int, int], int] = {}

    def _add(self, kind: str, children: Sequence[int] = (), r: str | None = None,
             g: str | None = None) -> int:  # fmt: skip
        self.kinds.append(kind)
        self.children.append(tuple(children))
        self.robot.append(r)
        self.goal.append(g)
        return len(self.kinds) - 1

    def add_expr(self, e: Mission) -> int:
        if isinstance(e, Task):
            if not (isinstance(e.robots, Robot) and isinstance(e.goals, Goal)):
                raise ValueError("the mission must be reduced to atomic visits first")
            return self._add("visit", r=e.robots.name, g=e.goals.name)
        kind = {And: "and", Or: "or", Then: "then"}[type(e)]
        return self._add(kind, [self.add_expr(p) for p in e.parts])  # type: ignore[arg-type]

    def _add_component(self, c: Component) -> int:
        slot_nodes = []
        for i, s in enumerate(c.slots):
            leaves = [self._add("visit", r=r, g=s.goal) for r in s.robots]
            n = leaves[0] if len(leaves) == 1 else self._add("or", leaves)
            self.slot_node[(c.id, i)] = n
            slot_nodes.append(n)
        for i, j in c.before:
            self.edges.append((slot_nodes[i], slot_nodes[j]))
        if c.groups:
            return self._add("and", self._grouped(c, slot_nodes))
        if len(slot_nodes) == 1:
            return slot_nodes[0]
        return self._add("or" if c.one_of else "and", slot_nodes)

    def _grouped(self, c: Component, slot_nodes: list[int]) -> list[int]:
        """The parts of a component with choice groups: every slot in no group, and per group
        an ``or`` of its options (each option an ``and`` of its slots)."""
        where = c.group_of()
        parts: list[int] = []
        done: set[int] = set()
        for i, n in enumerate(slot_nodes):
            if i not in where:
                parts.append(n)
                continue
            k = where[i][0]
            if k in done:
                continue
            done.add(k)
            opts = [
                slot_nodes[o[0]] if len(o) == 1 else self._add("and", [slot_nodes[j] for j in o])
                for o in c.groups[k]
            ]
            parts.append(self._add("or", opts))
        return parts

    def add_pnode(self, n: PNode) -> int:
        if isinstance(n, Component):
            return self._add_component(n)
        kids = [self.add_pnode(p) for p in n.parts]
        if isinstance(n, PAnd):
            for e in n.edges:
                self.edges.append((self.slot_node[e.before], self.slot_node[e.after]))
        kind = {PAnd: "and", POr: "or", PThen: "then"}[type(n)]
        return kids[0] if len(kids) == 1 else self._add(kind, kids)

    def build(self, root: int) -> VisitNet:
        return VisitNet(
            tuple(self.kinds),
            tuple(self.children),
            tuple(self.robot),
            tuple(self.goal),
            tuple(self.edges),
            root,
        )


@dataclass(frozen=True)
class Execution:
    """One execution and its cost: routes (goal names per robot) and completion times."""

    routes: dict[str, list[str]]
    times: dict[str, list[float]]
    makespan: float
    travel: float
    cost: float


def _choices(net: VisitNet, node: int) -> Iterator[tuple[list[int], list[tuple[int, int]]]]:
    """Every choice of ``|`` branches under ``node``: (chosen visits, precedences among them)."""
    kind = net.kinds[node]
    if kind == "visit":
        yield [node], []
        return
    kids = net.children[node]
    if kind == "or":
        for k in kids:
            yield from _choices(net, k)
        return
    for combo in itertools.product(*(list(_choices(net, k)) for k in kids)):
        visits = [v for vs, _ in combo for v in vs]
        prec = [p for _, ps in combo for p in ps]
        if kind == "then":
            for (a, _), (b, _) in itertools.pairwise(combo):
                prec.extend((x, y) for x in a for y in b)
        yield visits, prec


def _timeline(
    net: VisitNet,
    order: Mapping[str, Sequence[int]],
    prec: Sequence[tuple[int, int]],
    costs: TravelCosts,
) -> tuple[dict[int, float], float] | None:
    """Completion time of every visit and the total travel time; None when infeasible."""
    preds: dict[int, list[int]] = {v: [] for vs in order.values() for v in vs}
    arrive_after: dict[int, tuple[int | None, float]] = {}
    travel = 0.0
    for r, vs in order.items():
        s = costs.speed(r)
        prev: int | None = None
        for v in vs:
            g = net.goal[v]
            assert g is not None
            if prev is None:
                c = costs.robot_to_goal(r, g)
            else:
                pg = net.goal[prev]
                assert pg is not None
                c = 0.0 if pg == g else costs.goal_to_goal(pg, g)
            if math.isinf(c):
                return None
            leg = c / s
            travel += leg
            arrive_after[v] = (prev, leg)
            if prev is not None:
                preds[v].append(prev)
            prev = v
    for a, b in prec:
        preds[b].append(a)
    # Kahn's algorithm: a cycle of waits leaves visits unprocessed.
    indeg = {v: len(p) for v, p in preds.items()}
    succ: dict[int, list[int]] = {v: [] for v in preds}
    for v, ps in preds.items():
        for p in ps:
            succ[p].append(v)
    ready = [v for v, d in indeg.items() if d == 0]
    done: dict[int, float] = {}
    while ready:
        v = ready.pop()
        prev, leg = arrive_after[v]
        t = (0.0 if prev is None else done[prev]) + leg
        for p in preds[v]:
            t = max(t, done[p])
        done[v] = t
        for w in succ[v]:
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    if len(done) != len(preds):
        return None
    return done, travel


def executions(
    net: VisitNet, robots: Sequence[str], costs: TravelCosts, metric: Metric
) -> Iterator[Execution]:
    """Every feasible execution of ``net`` (robots not in the net get empty routes)."""
    for visits, prec in _choices(net, net.root):
        chosen = set(visits)
        prec = list(prec)
        for a, b in net.edges:
            prec.extend(
                (x, y) for x in net.leaves(a) if x in chosen for y in net.leaves(b) if y in chosen
            )
        own = {(a, b) for a, b in prec if net.robot[a] == net.robot[b]}
        per_robot: dict[str, list[int]] = {r: [] for r in robots}
        for v in visits:
            r = net.robot[v]
            assert r is not None
            per_robot.setdefault(r, []).append(v)
        names = list(per_robot)
        orders_per_robot = []
        for r in names:
            ok = []
            for perm in itertools.permutations(per_robot[r]):
                pos = {v: i for i, v in enumerate(perm)}
                if all(pos[a] < pos[b] for a, b in own if a in pos and b in pos):
                    ok.append(perm)
            orders_per_robot.append(ok)
        for combo in itertools.product(*orders_per_robot):
            order = dict(zip(names, combo, strict=True))
            res = _timeline(net, order, prec, costs)
            if res is None:
                continue
            done, travel = res
            makespan = max(done.values(), default=0.0)
            yield Execution(
                routes={r: [net.goal[v] for v in order[r]] for r in names},  # type: ignore[misc]
                times={r: [done[v] for v in order[r]] for r in names},
                makespan=makespan,
                travel=travel,
                cost=metric.cost(makespan, travel),
            )


def _net(mission: Mission | Plannable | VisitNet) -> VisitNet:
    if isinstance(mission, VisitNet):
        return mission
    if isinstance(mission, Plannable):
        return VisitNet.from_plannable(mission)
    return VisitNet.from_mission(mission)


def optimum(
    mission: Mission | Plannable | VisitNet,
    costs: TravelCosts,
    metric: Metric | None = None,
    robots: Sequence[str] = (),
) -> Execution | None:
    """The best execution by brute force, or None when every execution is infeasible.

    Ties are broken by the first execution found, so the result is deterministic.
    """
    metric = metric or Metric()
    best: Execution | None = None
    for ex in executions(_net(mission), robots, costs, metric):
        if best is None or ex.cost < best.cost:
            best = ex
    return best


def evaluate_routes(
    mission: Mission | Plannable | VisitNet,
    costs: TravelCosts,
    routes: Mapping[str, Sequence[str]],
    metric: Metric | None = None,
) -> float:
    """The cost of a plan given as routes: the best execution with exactly those routes.

    Returns ``inf`` when no execution of the mission has these routes (a wrong plan).
    Robots missing from ``routes`` must be idle.
    """
    metric = metric or Metric()
    want = {r: list(gs) for r, gs in routes.items() if gs}
    best = INF
    for ex in executions(_net(mission), list(routes), costs, metric):
        if {r: gs for r, gs in ex.routes.items() if gs} == want:
            best = min(best, ex.cost)
    return best
