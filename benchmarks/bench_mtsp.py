"""Min-max MTSP benchmark: grammps vs OR-Tools at equal wall-time budgets.

Three parts:

1. mTSPLib (eil51, berlin52, eil76, rat99 with m = 2, 3, 5, 7): closed tours from depot node 1,
   real Euclidean distances; gap to the best-known values of ``data/tsp/README``.
2. A few He & Hao "Set I" instances (same form); gap to the certificates / Table A.1.
3. Open paths with several starts and speeds (robots at the first m nodes of a TSPLIB instance,
   no return): against grammps' exact search where it finishes, against OR-Tools beyond.

grammps runs its iterated local search for the whole budget (``patience=0``); every solution
is re-evaluated from the coordinates. OR-Tools: routing library, PATH_CHEAPEST_ARC +
GUIDED_LOCAL_SEARCH, the cost matrix given whole (``RegisterTransitMatrix``, distances x1000
rounded, per robot divided by its speed), arc cost = that time, global span cost coefficient
1000 on the time dimension, as in the data README.

Run: ``python benchmarks/bench_mtsp.py [--budgets 1,10,20] [--quick] [--part 1,2,3]``
(``--quick``: a subset at 1 s). The full run takes about 25 minutes.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _data
from grammps.planner import mtsp
from grammps.planner.mtsp import SearchParams, solve_mtsp, solve_mtsp_closed

FloatArray = npt.NDArray[np.float64]

HE_HAO = ("mtsp100_3", "mtsp100_5", "mtsp150_5", "kroa200_5")


def ortools_routes(
    starts: list[int],
    ends: list[int],
    D: FloatArray,
    speeds: FloatArray,
    budget: float,
) -> list[list[int]]:
    """Min-max routes by OR-Tools; ``D`` over all nodes (goals, starts, ends)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    N = D.shape[0]
    m = len(starts)
    manager = pywrapcp.RoutingIndexManager(N, m, starts, ends)
    routing = pywrapcp.RoutingModel(manager)
    scale = 1000.0
    callbacks = []
    for r in range(m):
        # the whole integer matrix, not a Python callback per arc (which made OR-Tools spend
        # most of its budget in the interpreter)
        Ti = np.rint(D * scale / speeds[r]).astype(np.int64)
        cb = routing.RegisterTransitMatrix(Ti.tolist())
        callbacks.append(cb)
        routing.SetArcCostEvaluatorOfVehicle(cb, r)
    horizon = int(D[np.isfinite(D)].sum() * scale / speeds.min()) + 1
    routing.AddDimensionWithVehicleTransits(callbacks, 0, horizon, True, "time")
    routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(1000)
    prm = pywrapcp.DefaultRoutingSearchParameters()
    prm.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    prm.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    prm.time_limit.FromMilliseconds(int(budget * 1000))
    sol = routing.SolveWithParameters(prm)
    routes = []
    for r in range(m):
        index = routing.Start(r)
        seq = []
        index = sol.Value(routing.NextVar(index))
        while not routing.IsEnd(index):
            seq.append(manager.IndexToNode(index))
            index = sol.Value(routing.NextVar(index))
        routes.append(seq)
    return routes


def closed_makespan(D: FloatArray, routes: list[list[int]] | tuple[tuple[int, ...], ...]) -> float:
    """Longest closed tour from node 0, checking that the routes visit every node once."""
    n = D.shape[0]
    assert sorted(g for r in routes for g in r) == list(range(1, n)), "not a partition"
    best = 0.0
    for r in routes:
        seq = (0, *r, 0)
        best = max(best, sum(D[a, b] for a, b in itertools.pairwise(seq)))
    return float(best)


def run_closed(
    name: str, D: FloatArray, m: int, best: float, budgets: list[float], seeds: int
) -> dict[str, Any]:
    row: dict[str, Any] = {"instance": name, "m": m, "best": best}
    for b in budgets:
        vals = []
        for seed in range(seeds):
            sol = solve_mtsp_closed(
                D, m, method="ils", time_limit=b, params=SearchParams(patience=0), seed=seed
            )
            v = closed_makespan(D, sol.routes)
            assert abs(v - sol.value) <= 1e-6 * v
            vals.append(v)
        ours = statistics.median(vals)
        n = D.shape[0]
        ot = ortools_routes([0] * m, [0] * m, D, np.ones(m), b)
        otv = closed_makespan(D, ot)
        row[f"ours@{b:g}"] = ours
        row[f"ortools@{b:g}"] = otv
        print(
            f"  {name:12s} m={m} n={n} @{b:g}s ours {ours:9.2f} ({100 * (ours / best - 1):+.2f}%)"
            f"  OR-Tools {otv:9.2f} ({100 * (otv / best - 1):+.2f}%)",
            file=sys.stderr,
            flush=True,
        )
    return row


def open_instance(
    name: str, n_goals: int, m: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Robots at the first m nodes of a TSPLIB instance, the next n_goals nodes as goals."""
    c = _data.tsplib(name).coords
    assert m + n_goals <= c.shape[0]
    pts = c[: m + n_goals]
    E = _data.euclidean(pts)
    speeds = np.array([1.0, 1.5, 0.75, 1.25, 2.0, 0.5, 1.0][:m])
    return E[:m, m:].copy(), E[m:, m:].copy(), speeds, E


def run_open(name: str, n_goals: int, m: int, budget: float) -> dict[str, Any]:
    S, D, speeds, E = open_instance(name, n_goals, m)
    ours = solve_mtsp(
        S, D, speeds=speeds, method="ils", time_limit=budget, params=SearchParams(patience=0)
    )
    row: dict[str, Any] = {
        "instance": f"{name}[:{m}+{n_goals}]",
        "m": m,
        "n": n_goals,
        "ours": ours.value,
        "ours_s": ours.seconds,
    }
    if n_goals <= 13:
        tic = time.perf_counter()
        ex = solve_mtsp(S, D, speeds=speeds, method="exact")
        row["exact"] = ex.value
        row["exact_s"] = time.perf_counter() - tic
    # OR-Tools: nodes 0..m-1 robots, m..m+n-1 goals, one dummy end at cost 0
    N = m + n_goals
    Dx = np.zeros((N + 1, N + 1))
    Dx[:N, :N] = E
    ot = ortools_routes(list(range(m)), [N] * m, Dx, speeds, budget)
    routes = [[g - m for g in r] for r in ot]
    row["ortools"] = _open_makespan(S, D, speeds, routes)
    return row


def _open_makespan(
    S: FloatArray, D: FloatArray, speeds: FloatArray, routes: list[list[int]]
) -> float:
    n = D.shape[0]
    assert sorted(g for r in routes for g in r) == list(range(n)), "not a partition"
    out = 0.0
    for r, seq in enumerate(routes):
        if not seq:
            continue
        c = S[r, seq[0]] + sum(D[a, b] for a, b in itertools.pairwise(seq))
        out = max(out, c / speeds[r])
    return float(out)


def summarize(rows: list[dict[str, Any]], budgets: list[float], title: str) -> None:
    print(f"\n{title}")
    head = f"{'instance':12s} {'m':>2s} {'best':>9s}"
    for b in budgets:
        ours, ot = f"grammps@{b:g}", f"OR@{b:g}"
        head += f" | {ours:>12s} {'gap%':>6s} {ot:>9s} {'gap%':>6s}"
    print(head)
    for r in rows:
        line = f"{r['instance']:12s} {r['m']:2d} {r['best']:9.2f}"
        for b in budgets:
            o, t = r[f"ours@{b:g}"], r[f"ortools@{b:g}"]
            line += (
                f" | {o:12.2f} {100 * (o / r['best'] - 1):6.2f} {t:9.2f} "
                f"{100 * (t / r['best'] - 1):6.2f}"
            )
        print(line)
    for b in budgets:
        g1 = [100 * (r[f"ours@{b:g}"] / r["best"] - 1) for r in rows]
        g2 = [100 * (r[f"ortools@{b:g}"] / r["best"] - 1) for r in rows]
        wins = sum(r[f"ours@{b:g}"] < r[f"ortools@{b:g}"] - 1e-6 for r in rows)
        ties = sum(abs(r[f"ours@{b:g}"] - r[f"ortools@{b:g}"]) <= 1e-6 for r in rows)
        print(
            f"@{b:g}s: grammps median {statistics.median(g1):.2f} % worst {max(g1):.2f} % | "
            f"OR-Tools median {statistics.median(g2):.2f} % worst {max(g2):.2f} % | "
            f"grammps better on {wins}, equal on {ties} of {len(rows)}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", default="1,10,20", help="seconds per solve, comma-separated")
    ap.add_argument("--quick", action="store_true", help="a subset at 1 s")
    ap.add_argument(
        "--part", default="1,2,3", help="which parts to run (1 mTSPLib, 2 He & Hao, 3 open paths)"
    )
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--json", type=Path, help="also write the rows here")
    args = ap.parse_args(argv)
    budgets = [1.0] if args.quick else [float(x) for x in args.budgets.split(",")]
    parts = {int(x) for x in args.part.split(",")}
    mtsp.warmup()
    out: dict[str, Any] = {"budgets": budgets}
    if 1 in parts:
        inst = list(_data.MTSPLIB_BEST)
        if args.quick:
            inst = [("eil51", 2), ("eil51", 3), ("berlin52", 5), ("eil76", 3), ("rat99", 7)]
        rows = []
        for name, m in inst:
            D = _data.euclidean(_data.mtsplib(name, m).coords)
            rows.append(run_closed(name, D, m, _data.MTSPLIB_BEST[(name, m)], budgets, args.seeds))
        summarize(rows, budgets, "mTSPLib min-max (closed tours, depot node 1, real Euclidean)")
        out["mtsplib"] = rows
    if 2 in parts:
        names = HE_HAO[:1] if args.quick else HE_HAO
        rows = []
        for name in names:
            ins = _data.he_hao(name)
            D = _data.euclidean(ins.coords)
            rows.append(run_closed(name, D, ins.m, _data.he_hao_best(name), budgets, args.seeds))
        summarize(rows, budgets, "He & Hao Set I (closed tours, depot node 0)")
        out["he_hao"] = rows
    if 3 in parts:
        cases = [
            ("eil51", 10, 2),
            ("eil51", 12, 3),
            ("berlin52", 13, 2),
            ("eil76", 12, 4),
            ("eil51", 48, 3),
            ("eil76", 70, 5),
            ("kroA100", 95, 5),
        ]
        if args.quick:
            cases = cases[:2] + cases[4:5]
        b = budgets[0]
        rows = [run_open(*c, b) for c in cases]
        print(f"\nOpen paths, several starts and speeds (min-max time), budget {b:g} s")
        print(
            f"{'instance':22s} {'m':>2s} {'n':>3s} {'exact':>10s} {'grammps':>10s} "
            f"{'gap%':>6s} {'OR-Tools':>10s} {'vs exact/OR %':>14s}"
        )
        for r in rows:
            ref = r.get("exact")
            gap = 100 * (r["ours"] / ref - 1) if ref else float("nan")
            other = 100 * (r["ortools"] / (ref or r["ours"]) - 1)
            print(
                f"{r['instance']:22s} {r['m']:2d} {r['n']:3d} "
                f"{(f'{ref:10.2f}' if ref else '         -')} {r['ours']:10.2f} {gap:6.2f} "
                f"{r['ortools']:10.2f} {other:14.2f}"
            )
        print(
            "(last column: OR-Tools above the exact optimum, or above grammps where no "
            "exact value exists)"
        )
        out["open"] = rows
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
