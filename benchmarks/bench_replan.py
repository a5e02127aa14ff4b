"""Replanning vs planning afresh, on the paper's sizes.

For each case the same mission state is planned twice: by the long-lived planner after the
event (``replan``: cached components, warm starts) and by a new planner built from scratch on
the same state (``fresh``). Events: a small cost change (a newly seen obstacle lengthens the
paths into one goal by 3 %) and a goal reached (the robot now stands on it). Prints the time of
each, the ratio, and the two plans' costs.

    python benchmarks/bench_replan.py [--repeat N] [--time-limit S]
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import time
from dataclasses import dataclass, field

from rich.console import Console
from rich.table import Table

from grammps.mission.parser import parse_mission
from grammps.planner import MissionPlanner, PlannerParams


@dataclass
class DetourCosts:
    """Euclidean costs with a multiplicative detour on the paths into some goals."""

    robots: dict[str, tuple[float, float]]
    goals: dict[str, tuple[float, float]]
    detour: dict[str, float] = field(default_factory=dict)

    def robot_to_goal(self, robot: str, goal: str) -> float:
        return math.dist(self.robots[robot], self.goals[goal]) * self.detour.get(goal, 1.0)

    def goal_to_goal(self, a: str, b: str) -> float:
        if a == b:
            return 0.0
        f = max(self.detour.get(a, 1.0), self.detour.get(b, 1.0))
        return math.dist(self.goals[a], self.goals[b]) * f

    def speed(self, robot: str) -> float:
        return 1.0 + 0.25 * (int(robot[1:]) % 3)


def mission_text(robots: list[str], goals: list[str]) -> str:
    team = robots[0] if len(robots) == 1 else "(" + " | ".join(robots) + ")"
    return f"{team}({' & '.join(goals)})"


def case(n_robots: int, n_goals: int, seed: int) -> tuple[str, DetourCosts]:
    rng = random.Random(seed)
    robots = {f"R{i}": (rng.uniform(0, 100), rng.uniform(0, 100)) for i in range(n_robots)}
    goals = {f"G{i}": (rng.uniform(0, 100), rng.uniform(0, 100)) for i in range(n_goals)}
    return mission_text(list(robots), list(goals)), DetourCosts(robots, goals)


def measure(n_robots: int, n_goals: int, seed: int, time_limit: float) -> dict[str, float]:
    text, costs = case(n_robots, n_goals, seed)
    mission = parse_mission(text)
    names = list(costs.robots)
    params = PlannerParams(time_limit=time_limit, seed=seed)
    planner = MissionPlanner(mission, names, costs, params=params)
    first = planner.plan()
    out: dict[str, float] = {"first": first.plan_seconds}

    # 1. a small cost change: paths into the robots' next goals get 3 % longer
    nxt = [g for g in first.next_goals().values() if g]
    for g in nxt:
        costs.detour[g] = 1.03
    planner.update_costs()
    t = time.perf_counter()
    re = planner.plan()
    out["change_replan"] = time.perf_counter() - t
    t = time.perf_counter()
    fresh = MissionPlanner(mission, names, costs, params=params).plan()
    out["change_fresh"] = time.perf_counter() - t
    out["change_cost_replan"] = re.cost or math.inf
    out["change_cost_fresh"] = fresh.cost or math.inf

    # 2. a goal reached: the first robot with a route stands on its first goal
    robot = next(r for r, rt in re.routes.items() if rt)
    goal = re.routes[robot][0]
    costs.robots[robot] = costs.goals[goal]
    planner.goal_reached(robot, goal)
    planner.update_costs()
    t = time.perf_counter()
    re2 = planner.plan()
    out["goal_replan"] = time.perf_counter() - t
    rest = [g for g in costs.goals if g != goal]
    fresh_mission = parse_mission(mission_text(names, rest))
    t = time.perf_counter()
    fresh2 = MissionPlanner(fresh_mission, names, costs, params=params).plan()
    out["goal_fresh"] = time.perf_counter() - t
    out["goal_cost_replan"] = re2.cost or math.inf
    out["goal_cost_fresh"] = fresh2.cost or math.inf
    out["optimal"] = float(first.optimal)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="instances per size (default 5)")
    ap.add_argument("--time-limit", type=float, default=2.0, help="planner time limit")
    args = ap.parse_args()
    console = Console()
    table = Table(title="replan vs fresh plan (median over instances)")
    cols = ("size", "event", "replan s", "fresh s", "fresh / replan", "cost replan / fresh",
            "worst cost ratio")  # fmt: skip
    for col in cols:
        table.add_column(col, justify="right")
    MissionPlanner(parse_mission("R0(G0 & G1)"), ["R0"], case(1, 2, 0)[1]).plan()  # warm up
    for n_robots, n_goals in ((1, 8), (2, 8), (5, 18)):
        rows = [measure(n_robots, n_goals, s, args.time_limit) for s in range(args.repeat)]
        for ev in ("change", "goal"):
            rep = statistics.median(r[f"{ev}_replan"] for r in rows)
            fr = statistics.median(r[f"{ev}_fresh"] for r in rows)
            ratios = [r[f"{ev}_cost_replan"] / r[f"{ev}_cost_fresh"] for r in rows]
            table.add_row(
                f"{n_robots} x {n_goals}", ev, f"{rep:.4f}", f"{fr:.4f}", f"{fr / rep:.1f}",
                f"{statistics.median(ratios):.4f}", f"{max(ratios):.4f}",
            )  # fmt: skip
    console.print(table)


if __name__ == "__main__":
    main()
