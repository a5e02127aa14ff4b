"""Compile-time benchmark: the grammar compiler at scale, against its earlier version.

Cases (issue 8's goals in brackets):

* a one-robot sequence ``R1(G1 -> … -> Gn)`` (500 goals: <= 0.1 s);
* ``n`` choices ``R1(G1 | G2) & … & R1(G2n-1 | G2n)`` (20 choices: <= 0.1 s);
* a conjunction ``R1(G1 & … & Gn)`` (10,000 goals: <= 1 s);

each at several sizes, to show the growth. The peer is the compiler as of commit ``e776344``
(``git show e776344:src/grammps/mission/compile.py``, loaded as a module in a child process
with a time-out, on the sizes it can handle); the table gives the ratio where both finish.
Times are the best of ``--repeat`` runs of :func:`~grammps.mission.compile.compile_mission` on
an already parsed mission (parsing is not compiling).

Last, the 20-choice mission is planned (one robot, goals at random positions, Euclidean costs)
with ``--time-limit``: the plan must finish within it.

Run: ``python benchmarks/bench_compile.py [--repeat 3] [--timeout 60] [--time-limit 1] [--quick]``
"""

from __future__ import annotations

import argparse
import random
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

from grammps.mission.ast import Mission
from grammps.mission.compile import compile_mission
from grammps.mission.parser import parse_mission
from grammps.planner import EuclideanCosts, MissionPlanner, PlannerParams

PEER_COMMIT = "e776344"
REPO = Path(__file__).resolve().parents[1]


def sequence(n: int) -> str:
    """``R1(G1 -> … -> Gn)``."""
    return "R1(" + " -> ".join(f"G{i}" for i in range(1, n + 1)) + ")"


def choices(n: int) -> str:
    """``R1(G1 | G2) & … & R1(G2n-1 | G2n)``."""
    return " & ".join(f"R1(G{2 * i + 1} | G{2 * i + 2})" for i in range(n))


def conjunction(n: int) -> str:
    """``R1(G1 & … & Gn)``."""
    return "R1(" + " & ".join(f"G{i}" for i in range(1, n + 1)) + ")"


CASES: dict[str, tuple[Callable[[int], str], list[int], list[int], int]] = {
    # name: (mission, sizes, sizes the peer is tried on, the goal's size)
    "sequence": (sequence, [100, 200, 500, 1000, 4000], [50, 100, 200, 500], 500),
    "choices": (choices, [8, 16, 20, 100, 1000], [8, 12, 16, 20], 20),
    "conjunction": (conjunction, [1000, 10_000, 40_000], [1000, 3000, 10_000], 10_000),
}
GOALS = {"sequence": 0.1, "choices": 0.1, "conjunction": 1.0}

_PEER = textwrap.dedent(
    """
    import sys, time, types
    from grammps.mission.parser import parse_mission
    src = sys.stdin.read()
    mod = types.ModuleType("peer_compile")
    sys.modules["peer_compile"] = mod
    exec(compile(src, "peer_compile.py", "exec"), mod.__dict__)
    m = parse_mission(sys.argv[1])
    best = float("inf")
    for _ in range(int(sys.argv[2])):
        t = time.perf_counter()
        mod.compile_mission(m)
        best = min(best, time.perf_counter() - t)
    print(best)
    """
)


def timed(m: Mission, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        compile_mission(m)
        best = min(best, time.perf_counter() - t)
    return best


def peer_source() -> str | None:
    res = subprocess.run(
        ["git", "show", f"{PEER_COMMIT}:src/grammps/mission/compile.py"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )
    return res.stdout if res.returncode == 0 else None


def peer_time(src: str, text: str, repeat: int, timeout: float) -> float | None:
    """The peer's best time, or None past ``timeout`` seconds."""
    try:
        res = subprocess.run(
            [sys.executable, "-c", _PEER, text, str(repeat)],
            input=src,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=True,
        )
    except subprocess.TimeoutExpired:
        return None
    return float(res.stdout.strip().splitlines()[-1])


def plan_choices(n: int, time_limit: float, seed: int = 0) -> tuple[float, float, bool]:
    """Plan ``choices(n)``: (wall seconds of ``plan()``, cost, optimal)."""
    rng = random.Random(seed)
    goals = {f"G{i}": (rng.uniform(0, 100), rng.uniform(0, 100)) for i in range(1, 2 * n + 1)}
    costs = EuclideanCosts({"R1": (0.0, 0.0)}, goals)
    planner = MissionPlanner(
        parse_mission(choices(n)), ["R1"], costs, params=PlannerParams(time_limit=time_limit)
    )
    planner.plan()  # the first plan of a process may compile the kernels (not plan time)
    planner = MissionPlanner(
        parse_mission(choices(n)), ["R1"], costs, params=PlannerParams(time_limit=time_limit)
    )
    t = time.perf_counter()
    plan = planner.plan()
    took = time.perf_counter() - t
    assert plan.cost is not None
    return took, plan.cost, plan.optimal


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per peer run")
    ap.add_argument("--time-limit", type=float, default=1.0, help="plan time limit (s)")
    ap.add_argument("--quick", action="store_true", help="the goals' sizes only, peer short")
    args = ap.parse_args(argv)
    src = peer_source()
    if src is None:
        print(f"peer: commit {PEER_COMMIT} not found, comparing nothing")
    print(f"{'case':<12} {'size':>7} {'compile s':>10} {'peer s':>10} {'ratio':>8}  goal")
    failed = []
    for name, (make, sizes, peer_sizes, goal_size) in CASES.items():
        if args.quick:
            sizes = [goal_size]
            peer_sizes = [s for s in peer_sizes if s <= goal_size][:2]
        for n in sorted(set(sizes) | set(peer_sizes)):
            text = make(n)
            m = parse_mission(text)
            ours = timed(m, args.repeat)
            peer: float | None = None
            shown = "-"
            if src is not None and n in peer_sizes:
                peer = peer_time(src, text, args.repeat, args.timeout)
                shown = f"> {args.timeout:.0f}" if peer is None else f"{peer:.4f}"
            ratio = "-" if peer is None else f"{peer / max(ours, 1e-9):.0f}x"
            if src is not None and n in peer_sizes and peer is None:
                ratio = f"> {args.timeout / max(ours, 1e-9):.0f}x"
            goal = ""
            if n == goal_size:
                ok = ours <= GOALS[name]
                goal = f"<= {GOALS[name]} s: {'ok' if ok else 'MISSED'}"
                if not ok:
                    failed.append(f"{name} {n}")
            print(f"{name:<12} {n:>7} {ours:>10.4f} {shown:>10} {ratio:>8}  {goal}")
    took, cost, optimal = plan_choices(20, args.time_limit)
    ok = took <= args.time_limit
    if not ok:
        failed.append("plan 20 choices")
    print(
        f"\nplan of 20 choices, --time-limit {args.time_limit}: {took:.3f} s "
        f"({'within' if ok else 'OVER'} the limit), cost {cost:.2f}, "
        f"{'proved optimal' if optimal else 'best found'}"
    )
    if failed:
        print("goals missed: " + ", ".join(failed))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
