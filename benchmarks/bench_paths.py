"""Benchmark: the initial cost field on a 512 x 512 map with 20 % obstacles, against scipy.

For several goals, one complete cost field each:

* ``D* Lite (full field)``: ``DStarLite(grid, goal, full_field=True).field()`` — a fresh
  planner's first search (the one-key Dijkstra kernel that leaves D* Lite's state), constructor
  included;
* ``D* Lite loop``: the same field computed by the general D* Lite loop (two-part keys, the
  repair code path), to show what the fast first search saves;
* ``scipy``: ``scipy.sparse.csgraph.dijkstra`` from the goal on a graph built beforehand (the
  build, not counted, is timed apart).

Maps: Moving AI's ``random512-20-0`` and a seeded random 512 x 512 map with 20 % obstacles and
some caution cells. Each timing is the median of ``--repeat`` runs, the three methods taking
turns. Also prints the memory of one planner. Results must agree with scipy to 1e-9 relative.

Run: ``python benchmarks/bench_paths.py [--goals 5] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from grammps.paths import DStarLite, GridMap, grid_edges, read_map, warmup

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _data

DATA = _data.data_dir() / "movingai"


def interleaved(fns: list, repeat: int) -> tuple[list[float], list[object]]:  # type: ignore[type-arg]
    """Median time of each function, their runs interleaved so that load changes hit all."""
    ts: list[list[float]] = [[] for _ in fns]
    outs: list[object] = [None] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            outs[i] = fn()
            ts[i].append(time.perf_counter() - t0)
    return [statistics.median(t) for t in ts], outs


def loop_field(grid: GridMap, goal: tuple[int, int]) -> np.ndarray:
    p = DStarLite(grid, goal, full_field=True)
    p._pristine = False  # force the general D* Lite loop
    return p.field()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    warmup()
    rng = np.random.default_rng(0)
    synth = np.where(rng.random((512, 512)) < 0.1, 2.0, 1.0)
    synth[rng.random((512, 512)) < 0.2] = math.inf
    maps = {
        "random512-20-0": read_map(DATA / "random512-20-0.map"),
        "seeded 20% + caution": GridMap(synth),
    }
    bad = 0
    print(f"initial cost field, 512 x 512, median of {args.repeat}, {args.goals} goals per map")
    print(
        f"{'map':<22} {'goal':>10} {'D* Lite ms':>11} {'loop ms':>9} {'scipy ms':>9} "
        f"{'D*/scipy':>9} {'loop/scipy':>10}"
    )
    ratios, loop_ratios = [], []
    for name, grid in maps.items():
        src, dst, w = grid_edges(grid)
        n = grid.costs.size
        t0 = time.perf_counter()
        graph = sp.csr_matrix((w, (src, dst)), shape=(n, n))
        build = time.perf_counter() - t0
        free = np.argwhere(np.isfinite(grid.costs))
        for goal in free[rng.choice(len(free), args.goals, replace=False)]:
            g = (int(goal[0]), int(goal[1]))
            (t_d, t_l, t_s), (field, lfield, dist) = interleaved(
                [
                    lambda g=g, grid=grid: DStarLite(grid, g, full_field=True).field(),
                    lambda g=g, grid=grid: loop_field(grid, g),
                    lambda g=g, graph=graph, grid=grid: dijkstra(
                        graph, directed=True, indices=g[0] * grid.cols + g[1]
                    ),
                ],
                args.repeat,
            )
            want = np.asarray(dist).reshape(grid.shape)
            for got in (field, lfield):
                assert isinstance(got, np.ndarray)
                fin = np.isfinite(want)
                ok = np.array_equal(np.isfinite(got), fin) and np.allclose(
                    got[fin], want[fin], rtol=1e-9, atol=0
                )
                bad += not ok
            ratios.append(t_d / t_s)
            loop_ratios.append(t_l / t_s)
            print(
                f"{name:<22} {g!s:>10} {1e3 * t_d:11.1f} {1e3 * t_l:9.1f} {1e3 * t_s:9.1f} "
                f"{t_d / t_s:9.2f} {t_l / t_s:10.2f}"
            )
        print(f"{'':<22} (scipy graph build {1e3 * build:.0f} ms, not counted)")
    print(
        f"\nD* Lite / scipy: median {statistics.median(ratios):.2f}, worst {max(ratios):.2f}; "
        f"general loop / scipy: median {statistics.median(loop_ratios):.2f}"
    )
    grid = maps["random512-20-0"]
    p = DStarLite(grid, (0, 0), full_field=True)
    p.field()
    q = DStarLite(grid, (0, 0))
    q.cost_to_goal((511, 511))
    csr = graph.data.nbytes + graph.indices.nbytes + graph.indptr.nbytes
    print(
        f"memory per planner (512 x 512): full field {p.nbytes / 1e6:.1f} MB, focused "
        f"{q.nbytes / 1e6:.1f} MB ({q.nbytes / grid.costs.size:.0f} B/cell); scipy's graph "
        f"{csr / 1e6:.1f} MB + {n * 8 / 1e6:.1f} MB per distance array"
    )
    print(f"fields differing from scipy: {bad}")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
