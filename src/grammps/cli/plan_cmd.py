"""``grammps plan``: plan a mission on a scenario's costs and print the plan.

The costs are the scenario's: its cost tables, or straight lines between the positions; for a
simulation scenario (one with a world) the path planners' costs over what the robots know at
the start, as ``grammps run`` makes its first plan (:func:`grammps.sim.loop.start_costs`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from rich.console import Console
from rich.table import Table

from grammps.cli._common import COMPILING, load_mission, load_scenario, warm_kernels
from grammps.errors import InputError
from grammps.mission.metric import Metric, TravelCosts
from grammps.mission.printer import format_mission
from grammps.planner.planner import MissionPlanner, PlannerParams
from grammps.scenario import Scenario
from grammps.sim.loop import start_costs
from grammps.sim.scenario import SimScenario

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's arguments."""
    p.add_argument(
        "mission", nargs="?", help="mission text or @FILE (default: the scenario's mission)"
    )
    p.add_argument(
        "--scenario",
        metavar="FILE",
        help="scenario file (default: the built-in slide example); a simulation scenario "
        "(with a world) is planned on the path planners' costs over the map the robots know "
        "at the start, as 'grammps run' makes its first plan",
    )
    p.add_argument("--metric", help="minmax (default), sum, or weighted:A,B")
    p.add_argument(
        "--time-limit", type=float, default=2.0, metavar="S", help="search time (default 2 s)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the annealing (default 0)")
    p.add_argument(
        "--calibration",
        metavar="FILE|default|machine",
        help="exact/heuristic crossover table: a calibration file, 'default' (built in) or "
        "'machine' (measured here, cached); default: $GRAMMPS_CALIBRATION, else built in",
    )
    p.add_argument("--json", action="store_true", help="print the plan as JSON")


def _costs(scenario: Scenario) -> TravelCosts:
    """The scenario's travel costs; a simulation scenario's on its known map, settled."""
    if isinstance(scenario, SimScenario):
        costs = start_costs(scenario)
        costs.settle()  # the path planners search here, not against the planner's clock
        return costs
    return scenario.travel_costs()


def run(args: argparse.Namespace) -> int:
    """Plan and print; exit 1 when a mandatory goal is unreachable."""
    scenario = load_scenario(args.scenario)
    mission, _ = load_mission(args.mission, scenario)
    metric = Metric.parse(args.metric or scenario.metric or "minmax")
    if not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise InputError(
            f"--time-limit must be a positive number of seconds, not {args.time_limit}"
        )
    # numba compiles the kernels on a first run (a minute): say so on stderr, not in the output
    warm_kernels(lambda: print(f"grammps plan: {COMPILING} ...", file=sys.stderr, flush=True))
    planner = MissionPlanner(
        mission,
        scenario.robot_names,
        _costs(scenario),
        metric,
        PlannerParams(time_limit=args.time_limit, seed=args.seed, calibration=args.calibration),
    )
    plan = planner.plan()
    text = format_mission(mission)
    if args.json:
        print(json.dumps(plan.to_dict(text, metric.name), indent=2))
        return 0 if plan.feasible else 1
    console = Console(highlight=False)
    console.print(f"mission: {text}")
    console.print(f"scenario: {scenario.name}   metric: {metric.name}")
    table = Table("robot", "route", "completion times")
    for r in scenario.robot_names:
        route = " -> ".join(plan.routes[r]) or "(idle)"
        times = ", ".join(f"{t:.2f}" for t in plan.times[r])
        table.add_row(r, route, times)
    console.print(table)
    if plan.feasible:
        assert plan.cost is not None
        proof = "optimal" if plan.optimal else "best found (not proved optimal)"
        console.print(f"cost {plan.cost:.4f} ({proof}), planned in {plan.plan_seconds:.3f} s")
        return 0
    for u in plan.unreachable:
        console.print(f"unreachable: {u.goal} in {u.clause} ({u.reason})")
    console.print("the rest of the mission is planned above; the mission cannot be completed")
    return 1
