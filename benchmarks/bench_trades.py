"""Plan adoption hysteresis on random layouts: completion rate, mission time and trades, with
hysteresis off (the peer: every plan adopted, ``hysteresis_rel = hysteresis_abs = 0``) and on
(the defaults of ``SimParams``, or ``--rel`` / ``--abs``), in the same run.

Run: ``python benchmarks/bench_trades.py [--layouts N] [--seed S] [--rel R] [--abs A]
[--max-time T] [--seeds-only] [BASE ...]``

Each layout is a shipped scenario (``two-cars``, ``five-omni`` by default) with its goals moved
to random free points (uniform in the world, at least 3 m from the edges and from the bounding
box of every obstacle the scenario lists, 5 m from each other and from the robots' starts) and
another seed (so the unknown clutter moves too; ``--seeds-only``: the shipped goals, only the
seed changed); layout ``i`` of a base is the same for both
settings. A run that is not complete by ``--max-time`` simulated seconds (default 300: the
shipped runs take under 140 s) counts as not finished. The table gives, per base and setting:
runs finished, the median and mean mission time of the runs both settings finished, trades and
reorders per run (means), and plans kept by the hysteresis per run.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from grammps.scenario import load_yaml
from grammps.sim.loop import Simulation
from grammps.sim.scenario import SimScenario, shipped_scenarios

BASES = ("two-cars", "five-omni")


def _boxes(data: dict[str, Any]) -> list[tuple[float, float, float, float]]:
    """Bounding boxes of the obstacles a scenario lists."""
    sc = SimScenario.from_data(data, "layout")
    return [o.bbox() for o in sc.world.obstacles]


def layouts(base: str, n: int, seed: int, seeds_only: bool = False) -> Iterator[SimScenario]:
    """``n`` random layouts of the shipped scenario ``base`` (seeded); ``seeds_only``: the
    shipped goals, only the seed (the clutter) changed."""
    path = shipped_scenarios()[base]
    if seeds_only:
        sc = SimScenario.load(path)
        for i in range(n):
            yield sc.with_seed(seed * 1000 + i)
        return
    data = load_yaml(path)
    w, h = data["world"]["size"]
    boxes = _boxes(data)
    starts = [tuple(r["position"]) for r in data["robots"]]
    rng = np.random.default_rng([seed, BASES.index(base) if base in BASES else len(base)])
    for i in range(n):
        pts: list[tuple[float, float]] = []
        while len(pts) < len(data["goals"]):
            x, y = float(rng.uniform(3, w - 3)), float(rng.uniform(3, h - 3))
            if any(x0 - 3 <= x <= x1 + 3 and y0 - 3 <= y <= y1 + 3 for x0, y0, x1, y1 in boxes):
                continue
            if any(np.hypot(x - px, y - py) < 5 for px, py in [*pts, *starts]):
                continue
            pts.append((round(x, 1), round(y, 1)))
        goals = [{**g, "position": list(p)} for g, p in zip(data["goals"], pts, strict=True)]
        layout = {**data, "name": f"{base}-{i}", "seed": seed * 1000 + i, "goals": goals}
        yield SimScenario.from_data(layout, f"{base} layout {i}", str(path.parent))


def run(sc: SimScenario) -> dict[str, Any]:
    """One run's completion, mission time and counts."""
    res = Simulation(sc, record_frames=False).run()
    s = res.summary
    counts = s["event_counts"]
    return {
        "done": bool(s["completed"]),
        "time": float(s["mission_time"]),
        "trade": counts.get("trade", 0),
        "reorder": counts.get("reorder", 0),
        "keep": counts.get("keep", 0),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bases", nargs="*", default=list(BASES))
    ap.add_argument("--layouts", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rel", type=float, default=None, help="hysteresis_rel (default: SimParams)")
    ap.add_argument("--abs", type=float, default=None, help="hysteresis_abs (default: SimParams)")
    ap.add_argument("--max-time", type=float, default=300.0)
    ap.add_argument("--seeds-only", action="store_true", help="shipped goals, other seeds")
    args = ap.parse_args()
    on: dict[str, float] = {}
    if args.rel is not None:
        on["hysteresis_rel"] = args.rel
    if args.abs is not None:
        on["hysteresis_abs"] = args.abs
    settings = {"off": {"hysteresis_rel": 0.0, "hysteresis_abs": 0.0}, "on": on}
    head = (
        f"{'base':10s} {'setting':7s} {'finished':>9s} {'median s':>8s} {'mean s':>7s} "
        f"{'trades':>6s} {'reorders':>8s} {'kept':>5s} {'wall s':>6s}"
    )
    print(head)
    print("-" * len(head))
    for base in args.bases:
        out: dict[str, list[dict[str, Any]]] = {k: [] for k in settings}
        walls = dict.fromkeys(settings, 0.0)
        for sc in layouts(base, args.layouts, args.seed, args.seeds_only):
            for k, changes in settings.items():
                t0 = time.perf_counter()
                out[k].append(run(sc.with_sim(max_time=args.max_time, **changes)))
                walls[k] += time.perf_counter() - t0
        both = [i for i in range(args.layouts) if all(out[k][i]["done"] for k in settings)]
        for k, rs in out.items():
            times = [rs[i]["time"] for i in both]
            print(
                f"{base:10s} {k:7s} {sum(r['done'] for r in rs):>4d} / {len(rs):<2d} "
                f"{statistics.median(times) if times else float('nan'):8.1f} "
                f"{statistics.fmean(times) if times else float('nan'):7.1f} "
                f"{statistics.fmean(r['trade'] for r in rs):6.2f} "
                f"{statistics.fmean(r['reorder'] for r in rs):8.2f} "
                f"{statistics.fmean(r['keep'] for r in rs):5.2f} {walls[k]:6.1f}"
            )
        print(f"{'':10s} (times over the {len(both)} layouts both settings finished)")


if __name__ == "__main__":
    main()
