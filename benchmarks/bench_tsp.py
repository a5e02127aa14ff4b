"""TSP benchmark: TSPLIB closed tours and open paths, grammps vs OR-Tools at the same budget.

Closed tours use TSPLIB's nint distances and the proven optima; open paths start at node 1 and
end anywhere (references from ``data/tsp/README``, best known, not proven). Both solvers get
the same wall-time budget; grammps runs its iterated local search for the whole budget
(``patience=0``). OR-Tools: routing library, PATH_CHEAPEST_ARC + GUIDED_LOCAL_SEARCH, the
integer cost matrix given whole (``RegisterTransitMatrix``).

Run: ``python benchmarks/bench_tsp.py [--budget 1] [--seeds 1] [--quick]``
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _data
from grammps.planner import mtsp
from grammps.planner.mtsp import SearchParams
from grammps.planner.tsp import solve_tsp, solve_tsp_closed

FloatArray = npt.NDArray[np.float64]


def ortools_path(D: FloatArray, budget: float, closed: bool) -> tuple[float, float]:
    """OR-Tools GLS on integer costs ``D``: (tour or path length, seconds)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = D.shape[0]
    Dx = D if closed else np.pad(D, ((0, 1), (0, 1)))  # a free end: a dummy node at cost 0
    Di = np.rint(Dx).astype(np.int64)
    if closed:
        manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    else:
        manager = pywrapcp.RoutingIndexManager(n + 1, 1, [0], [n])
    routing = pywrapcp.RoutingModel(manager)
    # the whole integer matrix, not a Python callback per arc
    cb = routing.RegisterTransitMatrix(Di.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    prm = pywrapcp.DefaultRoutingSearchParameters()
    prm.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    prm.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    prm.time_limit.FromMilliseconds(int(budget * 1000))
    tic = time.perf_counter()
    sol = routing.SolveWithParameters(prm)
    took = time.perf_counter() - tic
    index = routing.Start(0)
    order = []
    while not routing.IsEnd(index):
        order.append(manager.IndexToNode(index))
        index = sol.Value(routing.NextVar(index))
    length = sum(D[a, b] for a, b in itertools.pairwise(order))
    if closed:
        length += D[order[-1], order[0]]
    return float(length), took


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=1.0, help="seconds per solve (default 1)")
    ap.add_argument("--seeds", type=int, default=1, help="grammps seeds per instance")
    ap.add_argument("--quick", action="store_true", help="three instances only")
    args = ap.parse_args(argv)
    names = list(_data.TSPLIB_OPT)
    if args.quick:
        names = ["eil51", "st70", "kroA100"]
    mtsp.warmup()
    prm = SearchParams(patience=0)
    rows: list[tuple[str, str, int, float, float, float, float, float]] = []
    for name in names:
        D = _data.nint(_data.tsplib(name).coords)
        n = D.shape[0]
        for kind in ("closed", "open"):
            ref = _data.TSPLIB_OPT[name] if kind == "closed" else _data.TSPLIB_OPEN_BEST[name]
            vals, times = [], []
            for seed in range(args.seeds):
                if kind == "closed":
                    sol = solve_tsp_closed(D, time_limit=args.budget, params=prm, seed=seed)
                    order = (0, *sol.order)
                    length = sum(D[a, b] for a, b in zip(order, (*order[1:], 0), strict=True))
                else:
                    sol = solve_tsp(
                        D[0, 1:], D[1:, 1:], time_limit=args.budget, params=prm, seed=seed
                    )
                    order = (0, *(g + 1 for g in sol.order))
                    length = sum(D[a, b] for a, b in itertools.pairwise(order))
                assert sorted(order) == list(range(n)), "not a tour"
                assert abs(length - sol.value) < 1e-6 * max(1.0, length)
                vals.append(sol.value)
                times.append(sol.seconds)
            ot, ot_t = ortools_path(D, args.budget, kind == "closed")
            rows.append(
                (name, kind, n, ref, statistics.median(vals), statistics.median(times), ot, ot_t)
            )
            r = rows[-1]
            print(
                f"  {name:9s} {kind:6s} ours {r[4]:9.0f} ({100 * (r[4] / ref - 1):+.2f}%)  "
                f"OR-Tools {ot:9.0f} ({100 * (ot / ref - 1):+.2f}%)",
                file=sys.stderr,
                flush=True,
            )
    print(f"TSP, budget {args.budget:g} s per solve, grammps median of {args.seeds} seed(s)")
    print(
        f"{'instance':10s} {'kind':6s} {'n':>4s} {'reference':>10s} {'grammps':>10s} "
        f"{'gap %':>7s} {'s':>5s} {'OR-Tools':>10s} {'gap %':>7s} {'s':>5s}"
    )
    for name, kind, n, ref_v, ours, t, ot_v, ot_t in rows:
        print(
            f"{name:10s} {kind:6s} {n:4d} {ref_v:10.0f} {ours:10.0f} "
            f"{100 * (ours / ref_v - 1):7.2f} {t:5.2f} {ot_v:10.0f} "
            f"{100 * (ot_v / ref_v - 1):7.2f} "
            f"{ot_t:5.2f}"
        )
    for kind in ("closed", "open"):
        g1 = [100 * (r[4] / r[3] - 1) for r in rows if r[1] == kind]
        g2 = [100 * (r[6] / r[3] - 1) for r in rows if r[1] == kind]
        print(
            f"{kind:6s} median gap: grammps {statistics.median(g1):.2f} %, "
            f"OR-Tools {statistics.median(g2):.2f} %; worst: grammps {max(g1):.2f} %, "
            f"OR-Tools {max(g2):.2f} %"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
