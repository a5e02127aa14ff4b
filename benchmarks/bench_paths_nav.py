"""Benchmark: a robot driving through unknown terrain, replanning as it senses.

The true map is Moving AI's ``random512-20-0`` (512 x 512, 20 % obstacles). The robot knows
nothing at first (every cell free), senses the cells within ``--radius`` cells of itself at
each step, and moves one cell along its current best path. Every step that senses a change is
a replan. The D* Lite (focused, the default) run fixes the trajectory and the change lists;
the other methods replay exactly the same replans:

* D* Lite keeping the full field (``full_field=True``);
* scipy: a full recomputation (``scipy.sparse.csgraph.dijkstra`` from the goal) per replan —
  timed on a graph already built, which favours scipy; the graph build is timed apart;
* repeated A*: a fresh numba A* from the robot to the goal per replan (octile heuristic, ties
  to the deeper node).

Every replan's cost is checked against scipy's (relative 1e-9): the mismatch count must be 0.

Run: ``python benchmarks/bench_paths_nav.py [--radius 3] [--pairs 2]``.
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
from numba import njit
from scipy.sparse.csgraph import dijkstra

from grammps.paths import Changes, DStarLite, GridMap, grid_edges, read_map, warmup
from grammps.paths import _kernels as K

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _data

DATA = _data.data_dir() / "movingai"
INF = math.inf


@njit(cache=True)
def astar(cost, off, offr, offc, wst, w, start, goal, g, stamp, tag, hk, hg, hn, res):  # type: ignore[no-untyped-def]
    """A* over the padded grid from ``start`` to ``goal``; returns (cost, expansions)."""
    gr = goal // w
    gc = goal - gr * w
    size = 0
    g[start] = 0.0
    stamp[start] = tag
    dr = abs(start // w - gr)
    dc = abs(start - (start // w) * w - gc)
    hk[0] = (
        (dr + (math.sqrt(2.0) - 1) * dc) if dr > dc else (dc + (math.sqrt(2.0) - 1) * dr)
    ) * res
    hg[0] = 0.0
    hn[0] = start
    size = 1
    exp = 0
    while size > 0:
        u = hn[0]
        gu = hg[0]
        size -= 1
        if size > 0:  # pop: move the last entry down
            n, a, b = hn[size], hk[size], hg[size]
            i = 0
            while True:
                m = 2 * i + 1
                if m >= size:
                    break
                if m + 1 < size and (
                    hk[m + 1] < hk[m] or (hk[m + 1] == hk[m] and hg[m + 1] > hg[m])
                ):
                    m += 1
                if hk[m] < a or (hk[m] == a and hg[m] > b):
                    hn[i], hk[i], hg[i] = hn[m], hk[m], hg[m]
                    i = m
                else:
                    break
            hn[i], hk[i], hg[i] = n, a, b
        if gu > g[u]:
            continue  # stale entry
        exp += 1
        if u == goal:
            return gu, exp
        cu = cost[u]
        for k in range(8):
            s = u + off[k]
            cs = cost[s]
            if cs == INF:
                continue
            if k >= 4 and (cost[u + offr[k]] == INF or cost[u + offc[k]] == INF):
                continue
            v = gu + wst[k] * (cs + cu)
            if stamp[s] != tag or v < g[s]:
                g[s] = v
                stamp[s] = tag
                sr = s // w
                dr = abs(sr - gr)
                dc = abs(s - sr * w - gc)
                f = (
                    v
                    + (
                        (dr + (math.sqrt(2.0) - 1) * dc)
                        if dr > dc
                        else (dc + (math.sqrt(2.0) - 1) * dr)
                    )
                    * res
                )
                i = size
                size += 1
                while i > 0:
                    p = (i - 1) >> 1
                    if hk[p] < f or (hk[p] == f and hg[p] >= v):
                        break
                    hn[i], hk[i], hg[i] = hn[p], hk[p], hg[p]
                    i = p
                hn[i], hk[i], hg[i] = s, f, v
    return INF, exp


class AStar:
    """Repeated A* on a padded copy of the known map."""

    def __init__(self, grid: GridMap) -> None:
        rows, cols = grid.shape
        self.w = cols + 2
        cost = np.full((rows + 2, cols + 2), INF)
        cost[1:-1, 1:-1] = grid.costs
        self.cost = cost.reshape(-1)
        n = self.cost.size
        self.off, self.offr, self.offc, self.wst = K.directions(self.w, grid.resolution)
        self.g = np.zeros(n)
        self.stamp = np.zeros(n, dtype=np.int64)
        self.tag = 0
        cap = 8 * n
        self.hk, self.hg, self.hn = np.zeros(cap), np.zeros(cap), np.zeros(cap, dtype=np.int64)
        self.res = grid.resolution * (1 - 1e-12)

    def flat(self, cell: tuple[int, int]) -> int:
        return (cell[0] + 1) * self.w + cell[1] + 1

    def update(self, ch: Changes) -> None:
        self.cost[(ch.rows + 1) * self.w + ch.cols + 1] = ch.costs

    def search(self, start: tuple[int, int], goal: tuple[int, int]) -> tuple[float, int]:
        self.tag += 1
        c, e = astar(
            self.cost, self.off, self.offr, self.offc, self.wst, self.w, self.flat(start),
            self.flat(goal), self.g, self.stamp, self.tag, self.hk, self.hg, self.hn, self.res,
        )  # fmt: skip
        return float(c), int(e)


def sensing_offsets(radius: float) -> np.ndarray:
    k = math.ceil(radius)
    return np.array(
        [(i, j) for i in range(-k, k + 1) for j in range(-k, k + 1) if i * i + j * j <= radius**2]
    )


def drive(truth: GridMap, start, goal, radius: float, max_steps: int = 5000):  # type: ignore[no-untyped-def]
    """Drive with focused D* Lite; return the replans (robot cell, changes) and their stats."""
    known = GridMap(np.ones(truth.shape), truth.origin, truth.resolution)
    costs = known.costs.copy()
    planner = DStarLite(known, goal)
    offs = sensing_offsets(radius)
    robot = start
    replans, times, exps, answers = [], [], [], []
    first = True
    for _ in range(max_steps):
        cells = offs + np.array(robot)
        ok = (cells[:, 0] >= 0) & (cells[:, 0] < truth.rows) & (cells[:, 1] >= 0)
        cells = cells[ok & (cells[:, 1] < truth.cols)]
        tv = truth.costs[cells[:, 0], cells[:, 1]]
        diff = tv != costs[cells[:, 0], cells[:, 1]]
        ch = Changes(cells[diff], tv[diff])
        costs[ch.rows, ch.cols] = ch.costs
        if len(ch) or first:
            e0 = planner.expansions
            t0 = time.perf_counter()
            planner.update(ch)
            planner.set_focus([robot])
            cost = planner.cost_to_goal(robot)
            path = planner.path_from(robot, max_cells=2)
            times.append(time.perf_counter() - t0)
            exps.append(planner.expansions - e0)
            replans.append((robot, ch))
            answers.append(cost)
            first = False
        else:
            path = planner.path_from(robot, max_cells=2)
        if robot == goal or not path:
            break
        robot = path[1]
    return replans, times, exps, answers, robot == goal


def replay_dstar(known0: GridMap, goal, replans, full: bool):  # type: ignore[no-untyped-def]
    p = DStarLite(known0, goal, full_field=full)
    times, exps, answers = [], [], []
    for robot, ch in replans:
        e0 = p.expansions
        t0 = time.perf_counter()
        p.update(ch)
        p.set_focus([robot])
        answers.append(p.cost_to_goal(robot))
        p.path_from(robot, max_cells=2)
        times.append(time.perf_counter() - t0)
        exps.append(p.expansions - e0)
    return times, exps, answers, p.nbytes


def replay_scipy(known0: GridMap, goal, replans):  # type: ignore[no-untyped-def]
    costs = known0.costs.copy()
    times, builds, answers = [], [], []
    n = costs.size
    src = goal[0] * known0.cols + goal[1]
    nbytes = 0
    for robot, ch in replans:
        costs[ch.rows, ch.cols] = ch.costs
        t0 = time.perf_counter()
        s, d, w = grid_edges(GridMap._trusted(costs.copy(), known0.origin, known0.resolution))
        graph = sp.csr_matrix((w, (s, d)), shape=(n, n))
        t1 = time.perf_counter()
        dist = dijkstra(graph, directed=True, indices=src)
        t2 = time.perf_counter()
        builds.append(t1 - t0)
        times.append(t2 - t1)
        answers.append(float(dist[robot[0] * known0.cols + robot[1]]))
        nbytes = graph.data.nbytes + graph.indices.nbytes + graph.indptr.nbytes + dist.nbytes
    return times, builds, answers, nbytes


def replay_astar(known0: GridMap, goal, replans):  # type: ignore[no-untyped-def]
    a = AStar(known0)
    times, exps, answers = [], [], []
    for robot, ch in replans:
        t0 = time.perf_counter()
        a.update(ch)
        c, e = a.search(robot, goal)
        times.append(time.perf_counter() - t0)
        exps.append(e)
        answers.append(c)
    return times, exps, answers, a.cost.nbytes + a.g.nbytes + a.stamp.nbytes


def close(a: float, b: float) -> bool:
    return a == b if (math.isinf(a) or math.isinf(b)) else abs(a - b) <= 1e-9 * max(1.0, b)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=float, default=3.0, help="sensing radius, cells")
    ap.add_argument("--pairs", type=int, default=2, help="start/goal pairs (corner to corner)")
    args = ap.parse_args(argv)
    warmup()
    truth = read_map(DATA / "random512-20-0.map")
    known0 = GridMap(np.ones(truth.shape), truth.origin, truth.resolution)
    AStar(known0).search((0, 0), (1, 1))  # compile
    n = truth.rows - 1
    corners = [((0, 0), (n, n)), ((n, 0), (0, n)), ((0, n // 2), (n, n // 2)), ((n, n), (0, 0))]
    rows = []
    mismatches = 0
    for start, goal in corners[: args.pairs]:
        fix = {c: 1.0 for c in (start, goal)}
        truth_p = truth.apply(Changes.of(fix))
        replans, t_f, e_f, ans_f, reached = drive(truth_p, start, goal, args.radius)
        t_full, e_full, ans_full, mem_full = replay_dstar(known0, goal, replans, True)
        _, _, ans_rf, mem_f = replay_dstar(known0, goal, replans, False)
        t_s, b_s, ans_s, mem_s = replay_scipy(known0, goal, replans)
        t_a, e_a, ans_a, mem_a = replay_astar(known0, goal, replans)
        for answers in (ans_f, ans_full, ans_rf, ans_a):
            mismatches += sum(not close(x, y) for x, y in zip(answers, ans_s, strict=True))
        rows.append(
            dict(start=start, goal=goal, reached=reached, replans=len(replans),
                 focused=(sum(t_f), max(t_f), sum(e_f), mem_f),
                 full=(sum(t_full), max(t_full), sum(e_full), mem_full),
                 scipy=(sum(t_s), max(t_s), min(t_s), statistics.median(t_s), sum(b_s), mem_s),
                 astar=(sum(t_a), max(t_a), sum(e_a), mem_a),
                 first=(t_f[0], e_f[0], t_full[0], e_full[0]))
        )  # fmt: skip
    print(f"navigation through unknown terrain: random512-20-0, sensing radius {args.radius:g}")
    hdr = f"{'method':<22} {'total s':>9} {'worst ms':>9} {'expansions':>11} {'memory MB':>10}"
    for r in rows:
        print(
            f"\n{r['start']} -> {r['goal']}: {r['replans']} replans, goal reached: {r['reached']}"
        )
        print(hdr)
        f, fu, s, a = r["focused"], r["full"], r["scipy"], r["astar"]
        for name, m in (("D* Lite (focused)", f), ("D* Lite (full field)", fu)):
            print(f"{name:<22} {m[0]:9.3f} {1e3 * m[1]:9.2f} {m[2]:11d} {m[3] / 1e6:10.1f}")
        print(f"{'scipy recompute':<22} {s[0]:9.3f} {1e3 * s[1]:9.2f} {'':>11} {s[5] / 1e6:10.1f}")
        print(f"{'  + graph building':<22} {s[0] + s[4]:9.3f}")
        print(f"{'repeated A*':<22} {a[0]:9.3f} {1e3 * a[1]:9.2f} {a[2]:11d} {a[3] / 1e6:10.1f}")
        fi = r["first"]
        print(
            f"first plan: focused {1e3 * fi[0]:.2f} ms / {fi[1]} expansions, "
            f"full field {1e3 * fi[2]:.2f} ms / {fi[3]} expansions"
        )
        for name, m in (("focused", f), ("full field", fu)):
            print(
                f"{name}: scipy/D* total {s[0] / m[0]:.1f}x; A*/D* expansions "
                f"{a[2] / m[2]:.1f}x; worst replan {1e3 * m[1]:.2f} ms vs scipy's fastest "
                f"recompute {1e3 * s[2]:.2f} ms (median {1e3 * s[3]:.2f})"
            )
    print(f"\ncost mismatches against scipy (all methods, all replans): {mismatches}")
    return 0 if mismatches == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
