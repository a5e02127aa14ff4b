"""Whole missions: the planner against best-known values, OR-Tools and its part-by-part plan.

Two mission families on the mTSPLib instances (eil51, berlin52, eil76, rat99 with m = 2, 3, 5,
7; robots at depot node 1) and He & Hao's mtsp100, mtsp150 and kroa200 sets (m = 3 … 30;
depot node 0):

1. **return home** — ``(R1 | … | Rm)(C1 & … & Cn) -> (R1 & … & Rm)(D)``, D the depot where
   the robots stand. Min-max (real Euclidean distances) equals the closed-tour min-max mTSP:
   gap to its best-known value (``data/tsp/README``). Sum (TSPLIB ``nint`` distances) equals
   one closed tour: gap to the TSPLIB optimum (mtsp100 is kroD100 and kroa200 kroA200, same
   coordinates; mtsp150 is no TSPLIB instance: its reference is grammps' own single closed
   tour at the largest budget, marked ``*``).
2. **multi-phase** — ``(R1 | … | Rm)(A…) -> (R1 & … & Rm)(K) -> (R1 | … | Rm)(B…)``: A the
   first half of the cities, K a rally point (the city nearest their centroid), B the rest; the
   robots end where their last visit is. Both metrics, real Euclidean.

Each mission is planned by grammps (``mission_search="whole"``, the default), by its part-by-part
plan (``mission_search="parts", stopping=None``: the planner before the whole-mission search),
and by OR-Tools on the equivalent routing model (PATH_CHEAPEST_ARC + GUIDED_LOCAL_SEARCH, the
time matrix given whole with ``RegisterTransitMatrix``, distances x1000 rounded; min-max by a
global span cost of coefficient 1000 on the time dimension plus the travel as arc cost, sum by
the arc cost alone; a multi-phase mission has one rally node per vehicle, allowed to that
vehicle only, and two barrier variables: every A visit's time <= T_A <= every rally's time <=
T_K <= every B visit's time, waiting allowed), at the same wall-time budgets, one after the
other. Every plan is re-scored by hand from the matrix under the spec's timeline (a visit of a
phase completes at the latest of its arrival and the last completion of the phase before).

A third part replans a few return-home missions after a reached goal (the warm start through
the whole-mission search) and compares with a fresh plan of the same state.

Run: ``python benchmarks/bench_mission.py [--budgets 1,10] [--quick] [--part 1,2,3]
[--instances eil51-3,mtsp100 …] [--metrics minmax,sum] [--peers parts,or|none] [--seeds 0,1,2]
[--json FILE]`` (``--seeds``: part 1 plans each mission once per seed and adds the worst gap)
(``--quick``: four instances, at 1 s unless ``--budgets`` is given). The full run takes about
80 minutes; ``--instances`` and ``--peers`` run a chunk of it.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _data
from grammps.mission.metric import Metric
from grammps.mission.parser import parse_mission
from grammps.planner import MissionPlanner, PlannerParams, whole
from grammps.planner.mtsp import SearchParams
from grammps.planner.tsp import solve_tsp_closed

FloatArray = npt.NDArray[np.float64]

HE_HAO = (
    "mtsp100_3", "mtsp100_5", "mtsp100_10", "mtsp100_20",
    "mtsp150_3", "mtsp150_5", "mtsp150_10", "mtsp150_20", "mtsp150_30",
    "kroa200_3", "kroa200_5", "kroa200_10", "kroa200_20",
)  # fmt: skip
#: TSPLIB optima (nint) of the coordinates of each base instance (README, solutions file).
SINGLE_TOUR = {"eil51": 426, "berlin52": 7542, "eil76": 538, "rat99": 1211,
               "mtsp100": 21294, "kroa200": 29368}  # fmt: skip
QUICK = (("eil51", 3), ("berlin52", 5), ("rat99", 3), ("mtsp100_3", 3))
NAN = float("nan")
#: The peers each mission is also planned by (``--peers``): the part-by-part plan, OR-Tools.
PEERS: set[str] = {"parts", "or"}
#: The planner's seeds (``--seeds``): each mission is planned once per seed; the table shows
#: the first seed's plan and, with several, the worst gap over the seeds.
SEEDS: list[int] = [0]


@dataclass
class MatrixCosts:
    """Costs from a matrix over nodes: robots and goals are nodes."""

    D: FloatArray
    robot_node: dict[str, int]
    goal_node: dict[str, int]

    def robot_to_goal(self, robot: str, goal: str) -> float:
        return float(self.D[self.robot_node[robot], self.goal_node[goal]])

    def goal_to_goal(self, a: str, b: str) -> float:
        return float(self.D[self.goal_node[a], self.goal_node[b]])

    def speed(self, robot: str) -> float:
        return 1.0


@dataclass(frozen=True)
class Mission:
    name: str
    m: int
    text: str
    costs: MatrixCosts
    phases: list[list[str]]  # goal names per phase, in order
    metric: Metric


def instances(
    quick: bool, only: Sequence[str] | None = None
) -> list[tuple[str, str, FloatArray, int]]:
    """``(label, base name, coordinates, m)``; node 0 is the depot.

    ``only``: the labels to keep (``eil51-3``, ``mtsp100_3``, …; a base name such as ``eil51``
    keeps all of its team sizes); it overrides ``quick``.
    """

    def keep(label: str, base: str, pair: tuple[str, int]) -> bool:
        if only is not None:
            return label in only or base in only
        return not quick or pair in QUICK

    out = []
    for name, m in _data.MTSPLIB_BEST:
        if keep(f"{name}-{m}", name, (name, m)):
            out.append((f"{name}-{m}", name, _data.mtsplib(name, m).coords, m))
    for name in HE_HAO:
        ins = _data.he_hao(name)
        if keep(name, name.split("_")[0], (name, ins.m)):
            out.append((name, name.split("_")[0], ins.coords, ins.m))
    if only is not None:
        known = {lb for lb, *_ in out} | {b for _, b, *_ in out}
        unknown = [x for x in only if x not in known]
        if unknown:
            raise SystemExit(f"bench_mission: unknown instances {unknown}")
    return out


def best_known(label: str, m: int) -> float:
    if label.startswith(("mtsp1", "kroa")):
        return _data.he_hao_best(label)
    return _data.MTSPLIB_BEST[(label.rsplit("-", 1)[0], m)]


def return_home(label: str, coords: FloatArray, m: int, metric: Metric) -> Mission:
    D = _data.euclidean(coords) if metric.alpha > 0 else _data.nint(coords)
    n = D.shape[0] - 1
    robots = [f"R{k + 1}" for k in range(m)]
    goals = {f"C{i}": i for i in range(1, n + 1)} | {"D": 0}
    team = "(" + " | ".join(robots) + ")"
    cities = [f"C{i}" for i in range(1, n + 1)]
    text = f"{team}({' & '.join(cities)}) -> ({' & '.join(robots)})(D)"
    costs = MatrixCosts(D, dict.fromkeys(robots, 0), goals)
    return Mission(label, m, text, costs, [cities, ["D"]], metric)


def multi_phase(label: str, coords: FloatArray, m: int, metric: Metric) -> Mission:
    D = _data.euclidean(coords)
    n = D.shape[0] - 1
    centre = coords[1:].mean(axis=0)
    k = 1 + int(np.argmin(((coords[1:] - centre) ** 2).sum(axis=1)))
    rest = [i for i in range(1, n + 1) if i != k]
    half = len(rest) // 2
    robots = [f"R{q + 1}" for q in range(m)]
    goals = {f"A{i}": i for i in rest[:half]} | {"K": k} | {f"B{i}": i for i in rest[half:]}
    team = "(" + " | ".join(robots) + ")"
    a = [f"A{i}" for i in rest[:half]]
    b = [f"B{i}" for i in rest[half:]]
    text = f"{team}({' & '.join(a)}) -> ({' & '.join(robots)})(K) -> {team}({' & '.join(b)})"
    costs = MatrixCosts(D, dict.fromkeys(robots, 0), goals)
    return Mission(label, m, text, costs, [a, ["K"], b], metric)


def rescore(ms: Mission, routes: dict[str, list[str]]) -> float:
    """The spec's timeline of a chain of phases, by hand (every visit checked once)."""
    c = ms.costs
    where = {g: k for k, ph in enumerate(ms.phases) for g in ph}
    need = {g: ms.m if len(ph) == 1 and len(ms.phases) > 1 and g in ("D", "K") else 1
            for ph in ms.phases for g in ph}  # fmt: skip
    seen = {g: 0 for g in need}
    for rt in routes.values():
        for g in rt:
            seen[g] += 1
    assert seen == need, "not every visit made once (or the rally / home by every robot)"
    at: dict[str, int | None] = dict.fromkeys(routes)
    clock = dict.fromkeys(routes, 0.0)
    order = {r: list(rt) for r, rt in routes.items()}
    release = travel = 0.0
    for k in range(len(ms.phases)):
        end = release
        for r in routes:
            while order[r] and where[order[r][0]] == k:
                g = order[r].pop(0)
                here = at[r]
                leg = c.robot_to_goal(r, g) if here is None else float(c.D[here, c.goal_node[g]])
                travel += leg
                clock[r] = max(clock[r] + leg, release)
                at[r] = c.goal_node[g]
                end = max(end, clock[r])
        release = end
    assert not any(order.values()), "a visit out of its phase"
    return ms.metric.cost(max(clock.values(), default=0.0), travel)


def plan_grammps(ms: Mission, budget: float, mode: str, seed: int = 0) -> tuple[float, float]:
    """(re-scored cost, seconds) of the planner's plan."""
    kw: dict[str, Any] = {} if mode == "whole" else {"mission_search": "parts", "stopping": None}
    robots = list(ms.costs.robot_node)
    params = PlannerParams(time_limit=budget, seed=seed, **kw)
    tic = time.perf_counter()
    p = MissionPlanner(parse_mission(ms.text), robots, ms.costs, ms.metric, params).plan()
    took = time.perf_counter() - tic
    assert p.cost is not None
    v = rescore(ms, p.routes)
    assert abs(v - p.cost) <= 1e-9 * max(1.0, v), (v, p.cost)
    return v, took


def plan_ortools(ms: Mission, budget: float) -> float | None:
    """The equivalent routing model solved by OR-Tools; its routes re-scored (None: none)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    c = ms.costs
    m = ms.m
    phases = ms.phases
    # nodes: 0 depot (start), the visits (a rally or home visit once per vehicle), an end node
    nodes: list[tuple[str, int]] = []  # (goal, vehicle or -1)
    for ph in phases:
        for g in ph:
            per_robot = len(ph) == 1 and len(phases) > 1
            nodes.extend((g, q) for q in (range(m) if per_robot else [-1]))
    N = len(nodes) + 2
    node_of = [0] + [c.goal_node[g] for g, _ in nodes] + [0]
    closed = phases[-1] == ["D"]  # return home: the home visits end the routes
    Dn = c.D[np.ix_(node_of, node_of)]
    Ti = np.rint(Dn * 1000).astype(np.int64)
    Ti[:, N - 1] = 0  # into the end node: free
    Ti[N - 1, :] = 0
    manager = pywrapcp.RoutingIndexManager(N, m, [0] * m, [N - 1] * m)
    routing = pywrapcp.RoutingModel(manager)
    cb = routing.RegisterTransitMatrix(Ti.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    horizon = int(Ti.sum()) + 1
    routing.AddDimension(cb, horizon, horizon, True, "time")
    dim = routing.GetDimensionOrDie("time")
    if ms.metric.alpha > 0:
        dim.SetGlobalSpanCostCoefficient(1000)
    solver = routing.solver()
    idx = {}
    for k, (_g, q) in enumerate(nodes, start=1):
        i = manager.NodeToIndex(k)
        idx[k] = i
        if q >= 0:  # (SetAllowedVehiclesForIndex's list argument fails in OR-Tools 9.15)
            routing.VehicleVar(i).SetValue(q)
    # the phases: every visit of one completes no later than every visit of the next (the
    # pairs between consecutive phases; waiting is the dimension's slack)
    start = 1
    groups: list[list[int]] = []
    for ph in phases:
        count = m if (len(ph) == 1 and len(phases) > 1) else len(ph)
        groups.append(list(range(start, start + count)))
        start += count
    for before, after in itertools.pairwise(groups):
        for x in before:
            for y in after:
                solver.Add(dim.CumulVar(idx[y]) >= dim.CumulVar(idx[x]))
    if closed:
        for q in range(m):  # home is the last visit: nothing after it but the end node
            last = manager.NodeToIndex(len(nodes) - m + 1 + q)
            solver.Add(routing.NextVar(last) == routing.End(q))
    prm = pywrapcp.DefaultRoutingSearchParameters()
    prm.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    prm.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    prm.time_limit.FromMilliseconds(int(budget * 1000))
    if closed:
        sol = routing.SolveWithParameters(prm)
    else:
        # with a rally between two phases OR-Tools' first-solution heuristics find nothing
        # (they fail on the cross-vehicle time constraints): it starts from a round-robin
        # assignment instead, feasible by waiting
        routing.CloseModelWithParameters(prm)
        init: list[list[int]] = [[] for _ in range(m)]
        for grp in groups:
            for t, k in enumerate(grp):
                q = nodes[k - 1][1]
                init[q if q >= 0 else t % m].append(k)
        first = routing.ReadAssignmentFromRoutes(init, True)
        sol = None if first is None else routing.SolveFromAssignmentWithParameters(first, prm)
    if sol is None:
        return None
    routes: dict[str, list[str]] = {}
    for q, r in enumerate(c.robot_node):
        i = sol.Value(routing.NextVar(routing.Start(q)))
        seq = []
        while not routing.IsEnd(i):
            seq.append(nodes[manager.IndexToNode(i) - 1][0])
            i = sol.Value(routing.NextVar(i))
        routes[r] = seq
    try:
        return rescore(ms, routes)
    except AssertionError:
        return None


def gap(v: float | None, ref: float) -> float:
    return float("nan") if v is None else 100.0 * (v / ref - 1.0)


def run(
    missions: Sequence[tuple[Mission, float]], budgets: list[float], title: str, ref_name: str
) -> list[dict[str, Any]]:
    rows = []
    for ms, ref in missions:
        row: dict[str, Any] = {"instance": ms.name, "m": ms.m, "ref": ref}
        for b in budgets:
            w, wt = plan_grammps(ms, b, "whole", SEEDS[0])
            others = [plan_grammps(ms, b, "whole", s)[0] for s in SEEDS[1:]]
            row[f"seeds@{b:g}"] = [w, *others]
            if others:
                print(
                    f"  {title[:12]:12s} {ms.name:12s} @{b:g}s seeds {SEEDS}: "
                    + " ".join(f"{v:.2f} ({gap(v, ref):+.2f}%)" for v in [w, *others]),
                    file=sys.stderr,
                    flush=True,
                )
            p, pt = plan_grammps(ms, b, "parts") if "parts" in PEERS else (NAN, NAN)
            o = plan_ortools(ms, b) if "or" in PEERS else None
            row |= {f"whole@{b:g}": w, f"whole_s@{b:g}": wt, f"parts@{b:g}": p,
                    f"parts_s@{b:g}": pt, f"or@{b:g}": o}  # fmt: skip
            print(
                f"  {title[:12]:12s} {ms.name:12s} @{b:g}s whole {w:10.2f} ({gap(w, ref):+.2f}%, "
                f"{wt:.1f} s) parts {p:10.2f} OR {o if o is not None else float('nan'):10.2f}",
                file=sys.stderr,
                flush=True,
            )
        rows.append(row)
    table(rows, budgets, title, ref_name)
    return rows


def table(rows: list[dict[str, Any]], budgets: list[float], title: str, ref_name: str) -> None:
    print(f"\n{title}")
    head = f"{'instance':12s} {'m':>2s} {ref_name:>10s}"
    many = len(SEEDS) > 1
    for b in budgets:
        head += f" | {'grammps@' + f'{b:g}':>12s} {'gap%':>6s} {'s':>5s} {'parts%':>7s} {'OR%':>7s}"
        if many:
            head += f" {'worst%':>7s}"
    print(head)
    for r in rows:
        line = f"{r['instance']:12s} {r['m']:2d} {r['ref']:10.2f}"
        for b in budgets:
            w, p, o = r[f"whole@{b:g}"], r[f"parts@{b:g}"], r[f"or@{b:g}"]
            line += (
                f" | {w:12.2f} {gap(w, r['ref']):6.2f} {r[f'whole_s@{b:g}']:5.1f} "
                f"{gap(p, r['ref']):7.2f} {gap(o, r['ref']):7.2f}"
            )
            if many:
                line += f" {gap(max(r[f'seeds@{b:g}']), r['ref']):7.2f}"
        print(line)
    for b in budgets:
        gw = [gap(r[f"whole@{b:g}"], r["ref"]) for r in rows]
        gp = [gap(r[f"parts@{b:g}"], r["ref"]) for r in rows]
        gp = [g for g in gp if g == g] or [NAN]
        go = [gap(r[f"or@{b:g}"], r["ref"]) for r in rows if r[f"or@{b:g}"] is not None]
        vs_or = [r[f"whole@{b:g}"] <= r[f"or@{b:g}"] + 1e-6 for r in rows
                 if r[f"or@{b:g}"] is not None]  # fmt: skip
        vs_parts = [r[f"whole@{b:g}"] / r[f"parts@{b:g}"] - 1 for r in rows]
        vs_parts = [v for v in vs_parts if v == v] or [NAN]
        print(
            f"@{b:g}s: grammps median {statistics.median(gw):.2f} % worst {max(gw):.2f} % | "
            f"part by part median {statistics.median(gp):.2f} % worst {max(gp):.2f} % | "
            f"OR-Tools median {statistics.median(go) if go else float('nan'):.2f} % worst "
            f"{max(go) if go else float('nan'):.2f} % (no solution on {len(rows) - len(go)}) | "
            f"grammps at or below OR-Tools on {sum(vs_or)} of {len(vs_or)} | "
            f"vs part by part median {100 * statistics.median(vs_parts):+.2f} %"
        )


def replans(quick: bool, budget: float) -> None:
    """Replan after a reached goal (warm) vs a fresh plan of the same state."""
    print(f"\nReplanning a return-home mission after a reached goal (limit {budget:g} s)")
    print(f"{'instance':12s} {'fresh s':>8s} {'replan s':>9s} {'ratio':>6s} {'cost ratio':>10s}")
    picks = ("eil51-3", "eil76-5", "rat99-3", "mtsp100_5")
    for label, _base, coords, m in instances(False):
        if label not in picks or (quick and label != "eil51-3"):
            continue
        ms = return_home(label, coords, m, Metric())
        robots = list(ms.costs.robot_node)
        params = PlannerParams(time_limit=budget)
        planner = MissionPlanner(parse_mission(ms.text), robots, ms.costs, ms.metric, params)
        first = planner.plan()
        r = next(r for r, rt in first.routes.items() if rt)
        g = first.routes[r][0]
        ms.costs.robot_node[r] = ms.costs.goal_node[g]  # the robot now stands on its goal
        planner.goal_reached(r, g)
        planner.update_costs()
        tic = time.perf_counter()
        again = planner.plan()
        t_re = time.perf_counter() - tic
        text = ms.text.replace(f" & {g} ", " ").replace(f"({g} & ", "(").replace(f" & {g})", ")")
        tic = time.perf_counter()
        fresh = MissionPlanner(parse_mission(text), robots, ms.costs, ms.metric, params).plan()
        t_fr = time.perf_counter() - tic
        assert again.cost is not None and fresh.cost is not None
        print(
            f"{label:12s} {t_fr:8.3f} {t_re:9.3f} {t_fr / t_re:6.1f} "
            f"{again.cost / fresh.cost:10.4f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", default="1,10", help="seconds per plan, comma-separated")
    ap.add_argument("--quick", action="store_true", help="four instances at 1 s")
    ap.add_argument("--part", default="1,2,3", help="1 return home, 2 multi-phase, 3 replans")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    ap.add_argument(
        "--instances",
        help="comma-separated labels (eil51-3, mtsp100_5, …) or base names (eil51: every m); "
        "overrides --quick's instance choice",
    )
    ap.add_argument("--metrics", default="minmax,sum", help="minmax, sum or both (parts 1, 2)")
    ap.add_argument("--peers", default="parts,or", help="also plan by: parts, or (OR-Tools), none")
    ap.add_argument(
        "--seeds", default="0", help="planner seeds, comma-separated (part 1: worst gap column)"
    )
    args = ap.parse_args(argv)
    SEEDS[:] = [int(x) for x in args.seeds.split(",")]
    quick_budget = args.quick and args.budgets == "1,10"
    budgets = [1.0] if quick_budget else [float(x) for x in args.budgets.split(",")]
    parts = {int(x) for x in args.part.split(",")}
    metrics = set(args.metrics.split(","))
    PEERS.clear()
    PEERS.update(p for p in args.peers.split(",") if p in ("parts", "or"))
    only = None if args.instances is None else args.instances.split(",")
    whole.warmup()
    ins = instances(args.quick, only)
    out: dict[str, Any] = {"budgets": budgets}
    if 1 in parts and "minmax" in metrics:
        mm = [(return_home(lb, c, m, Metric()), best_known(lb, m)) for lb, _, c, m in ins]
        out["home_minmax"] = run(mm, budgets, "Return home, min-max (real Euclidean)", "best")
    if 1 in parts and "sum" in metrics:
        ss = []
        for lb, base, c, m in ins:
            ref = SINGLE_TOUR.get(base)
            if ref is None:  # no TSPLIB instance: grammps' own closed tour, longest budget
                D = _data.nint(c)
                prm = SearchParams(patience=0)
                ref = solve_tsp_closed(D, time_limit=max(budgets), params=prm).value
                lb = lb + "*"
            ss.append((return_home(lb, c, m, Metric.parse("sum")), float(ref)))
        out["home_sum"] = run(ss, budgets, "Return home, sum (TSPLIB nint)", "one tour")
    if 2 in parts:
        for metric, tag in ((Metric(), "min-max"), (Metric.parse("sum"), "sum")):
            if tag.replace("-", "") not in metrics:
                continue
            ms = [multi_phase(lb, c, m, metric) for lb, _, c, m in ins]
            title = f"Multi-phase A -> K -> B, {tag} (real Euclidean)"
            out[f"multi_{tag}"] = run_multi(ms, budgets, title)
    if 3 in parts:
        replans(args.quick, max(budgets) if not args.quick else 1.0)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


def run_multi(
    missions: Sequence[Mission], budgets: list[float], title: str
) -> list[dict[str, Any]]:
    """Multi-phase missions: no best-known value; gaps to OR-Tools at the same budget."""
    rows = []
    for ms in missions:
        row: dict[str, Any] = {"instance": ms.name, "m": ms.m}
        for b in budgets:
            w, wt = plan_grammps(ms, b, "whole")
            p = plan_grammps(ms, b, "parts")[0] if "parts" in PEERS else NAN
            o = plan_ortools(ms, b) if "or" in PEERS else None
            row |= {f"whole@{b:g}": w, f"whole_s@{b:g}": wt, f"parts@{b:g}": p,
                    f"or@{b:g}": o}  # fmt: skip
            print(
                f"  multi        {ms.name:12s} @{b:g}s whole {w:10.2f} ({wt:.1f} s) parts "
                f"{p:10.2f} OR {o if o is not None else float('nan'):10.2f}",
                file=sys.stderr,
                flush=True,
            )
        rows.append(row)
    print(f"\n{title}")
    head = f"{'instance':12s} {'m':>2s}"
    for b in budgets:
        head += (
            f" | {'grammps@' + f'{b:g}':>12s} {'s':>5s} {'OR-Tools':>10s} {'vs OR%':>7s} "
            f"{'vs parts%':>9s}"
        )
    print(head)
    for r in rows:
        line = f"{r['instance']:12s} {r['m']:2d}"
        for b in budgets:
            w, p, o = r[f"whole@{b:g}"], r[f"parts@{b:g}"], r[f"or@{b:g}"]
            ot = f"{o:10.2f}" if o is not None else "         -"
            line += (
                f" | {w:12.2f} {r[f'whole_s@{b:g}']:5.1f} {ot} "
                f"{gap(w, o) if o is not None else float('nan'):7.2f} {gap(w, p):9.2f}"
            )
        print(line)
    for b in budgets:
        with_or = [r for r in rows if r[f"or@{b:g}"] is not None]
        vo = [gap(r[f"whole@{b:g}"], r[f"or@{b:g}"]) for r in with_or]
        vp = [gap(r[f"whole@{b:g}"], r[f"parts@{b:g}"]) for r in rows]
        vp = [v for v in vp if v == v] or [NAN]
        below = sum(v <= 1e-6 for v in vo)
        print(
            f"@{b:g}s: grammps vs OR-Tools median {statistics.median(vo) if vo else 0:.2f} % "
            f"worst {max(vo) if vo else 0:.2f} %, at or below on {below} of {len(vo)} "
            f"(OR-Tools without a solution on {len(rows) - len(vo)}) | vs part by part median "
            f"{statistics.median(vp):.2f} % worst {max(vp):.2f} %"
        )
    return rows


if __name__ == "__main__":
    raise SystemExit(main())
