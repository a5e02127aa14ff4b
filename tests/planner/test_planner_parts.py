"""The mission planner split by responsibility: each part works, and is used, on its own."""

from __future__ import annotations

import inspect
import math
from collections import Counter
from pathlib import Path

import grammps.planner.planner as planner_module
from grammps.mission import compile_mission, parse_mission
from grammps.mission.costs import EuclideanCosts
from grammps.planner import MissionPlanner
from grammps.planner.events import Reporter
from grammps.planner.live import LComp, LGroup
from grammps.planner.memo import ComponentCache, CostMemo
from grammps.planner.progress import Progress
from grammps.planner.prune import dead_slots, feasible, prune
from grammps.planner.result import EventKind, Plan, Unreachable

PUBLIC = {
    "adopt",
    "amend",
    "adopted_plan",
    "assignments",
    "costs",
    "done",
    "evaluate",
    "failed",
    "finished",
    "goal_reached",
    "last_plan",
    "plan",
    "remaining_mission",
    "replan",
    "robot_failed",
    "unreachable_events",
    "update_costs",
    "visits",
}


def test_mission_planner_is_a_thin_facade() -> None:
    own = {k for k in vars(MissionPlanner) if not k.startswith("__")}
    assert own == PUBLIC, own ^ PUBLIC
    src = Path(inspect.getfile(planner_module)).read_text(encoding="utf-8")
    assert len(src.splitlines()) < 320
    for name in ("search", "progress", "prune", "memo", "events", "amend", "params"):
        mod = Path(planner_module.__file__).with_name(f"{name}.py")
        assert len(mod.read_text(encoding="utf-8").splitlines()) < 600, name


class CountingCosts(EuclideanCosts):
    def __init__(self, *a: object) -> None:
        super().__init__(*a)  # type: ignore[arg-type]
        self.asked: Counter[tuple[str, str, str]] = Counter()

    def robot_to_goal(self, robot: str, goal: str) -> float:
        self.asked["rg", robot, goal] += 1
        return super().robot_to_goal(robot, goal)

    def goal_to_goal(self, a: str, b: str) -> float:
        self.asked["gg", a, b] += 1
        return super().goal_to_goal(a, b)


def _world() -> CountingCosts:
    goals = {f"G{i}": (float(i), float(i % 3)) for i in range(1, 7)}
    return CountingCosts({"R1": (0.0, 0.0), "R2": (6.0, 0.0)}, goals)


def test_the_cost_memo_asks_each_cost_once_per_version() -> None:
    costs = _world()
    p = MissionPlanner(parse_mission("(R1 | R2)(G1 & G2 & G3) -> R1(G4 & G5 & G6)"),
                       ["R1", "R2"], costs)  # fmt: skip
    p.plan()
    p.plan()
    assert costs.asked and max(costs.asked.values()) == 1
    p.update_costs()
    p.plan()
    assert max(costs.asked.values()) == 2


def test_cost_memo_builds_problems_and_forgets() -> None:
    costs = _world()
    prog = Progress(compile_mission(parse_mission("R1(G1 & G2)")))
    memo = CostMemo(costs, ["R1", "R2"], prog.goal)
    live = prog.live()
    assert live is not None
    refs = [(0, 0), (0, 1)]
    p, goals = memo.problem(refs, [], {r: ["R1"] for r in refs})
    assert goals == ["G1", "G2"]
    assert p.start_cost[0, 0] == costs.robot_to_goal("R1", "G1")
    assert math.isinf(p.start_cost[1, 0])  # R2 may visit none of the slots
    assert memo.gg("G1", "G1") == 0.0
    memo.clear()
    n = sum(costs.asked.values())
    memo.rg("R1", "G1")
    assert sum(costs.asked.values()) == n + 1


def test_progress_knows_the_structure_without_costs() -> None:
    prog = Progress(compile_mission(parse_mission("R1(G1) -> R2(G2)")))
    first, second = ((c.id, 0) for c in prog.plannable.components)
    assert prog.goal(first) == "G1" and prog.goal(second) == "G2"
    assert prog.can_complete(first) and not prog.can_complete(second)
    prog.mark_done(first, "R1", 1.0)
    assert prog.can_complete(second) and not prog.finished
    prog.mark_done(second, "R2", 2.0)
    assert prog.finished and prog.live() is None


def test_a_reached_branch_commits_its_or() -> None:
    prog = Progress(compile_mission(parse_mission("R1(G1 & G2) | R2(G3 & G4)")))
    live = prog.live()
    assert isinstance(live, LGroup) and live.op == "or" and len(live.parts) == 2
    ref = next((c.id, 0) for c in prog.plannable.components if c.slots[0].goal == "G3")
    prog.mark_done(ref, "R2", None)
    left = prog.live()
    assert isinstance(left, LComp) and [prog.goal(r) for r in left.refs] == ["G4"]


def test_pruning_takes_out_what_no_robot_reaches() -> None:
    prog = Progress(compile_mission(parse_mission("R1(G1) & R1(G2 | G3)")))
    live = prog.live()
    assert live is not None
    far = {"G1": math.inf, "G2": math.inf, "G3": 1.0}
    dead = dead_slots(live, prog.goal, lambda r, g: far[g], lambda a, b: math.inf)
    assert {prog.goal(s) for s in dead} == {"G1", "G2"}
    assert not feasible(live, dead)
    dropped: list[tuple[int, int]] = []
    kept = prune(live, dead, dropped)
    assert kept is not None
    assert [prog.goal(s) for s in dropped] == ["G1"]  # G2 was only one option of a choice


def test_the_reporter_reports_changes_only() -> None:
    prog = Progress(compile_mission(parse_mission("R1(G1)")))
    rep = Reporter(prog)
    u = rep.unreachable((0, 0))
    assert u == Unreachable("G1", prog.clause((0, 0)), "unreachable")
    plan = Plan({"R1": []}, {"R1": []}, None, 0.0, 0.0, False, (u,), 0.0)
    assert [e.kind for e in rep.changes(plan)] == [EventKind.UNREACHABLE]
    assert rep.changes(plan) == []
    ok = Plan({"R1": ["G1"]}, {"R1": [1.0]}, 1.0, 1.0, 1.0, True, (), 0.0)
    assert [e.kind for e in rep.changes(ok)] == [EventKind.REACHABLE_AGAIN]
    prog.failed.add("R1")
    assert rep.unreachable((0, 0)).reason == "no robot left"


def test_the_component_cache_matches_by_fingerprint() -> None:
    from grammps.planner.live import PartSolution

    cache = ComponentCache()
    sol = PartSolution({"R1": [(0, 0)]}, True)
    cache.put(("comp", 0), b"a", sol)
    assert cache.hit(("comp", 0), b"a") is sol
    assert cache.hit(("comp", 0), b"b") is None
    cache.parts[1] = {"R1": []}
    cache.clear()
    assert cache.get(("comp", 0)) is None and not cache.parts
