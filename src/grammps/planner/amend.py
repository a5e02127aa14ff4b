"""Amendments: the remaining mission as text, and a new mission in place of what is left.

An amendment (docs/mission-language.md, "Amendments") is a mission text for what is left of the
running mission. :func:`remaining` prints what is left back in the grammar: the live part of the
compiled form (completed visits pruned, committed ``|`` branches resolved, failed robots
struck), written over single visits and regrouped into tasks where the meaning allows.
:func:`check` reads an amendment the way the command line reads a mission (the same errors),
and refuses failed robots and goals moved; :func:`build` makes the planner's working state for
a compiled mission, the same for the first mission and for every amendment.

The text of what is left is series-parallel: the precedences among the visits left are those of
the original mission restricted to them, and ``&``/``->`` trees give exactly the orders without an
"N" (a restriction of such an order has none either). The printer therefore recovers the tree
from the order alone: the visits split into parts no order connects (an ``&``), else into blocks
each wholly before the next (a ``->``). A choice (an ``|`` node, a choice of goal, a choice group)
is one unit of that order, printed on its own.

>>> from grammps.mission import parse_mission
>>> from grammps.planner import MissionPlanner, TableCosts
>>> costs = TableCosts({"R1": {"G1": 1.0, "G2": 2.0}}, {"G1": {"G2": 1.0, "G3": 1.0}},
...                    symmetric=True)
>>> p = MissionPlanner(parse_mission("R1(G1 -> (G2 | G3))"), ["R1"], costs)
>>> _ = p.goal_reached("R1", "G1", 1.0)
>>> p.remaining_mission()
'R1(G2 | G3)'
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection, Mapping, Sequence
from typing import Any, TypeAlias

from grammps.errors import InputError
from grammps.mission.ast import And, Goal, Mission, Or, Robot, Task, Then, make
from grammps.mission.costs import EuclideanCosts
from grammps.mission.errors import MissionNameError
from grammps.mission.metric import Metric, TravelCosts
from grammps.mission.parser import RESERVED_WORDS, parse_mission
from grammps.mission.plannable import Plannable, SlotRef
from grammps.mission.printer import format_mission
from grammps.planner.events import Reporter
from grammps.planner.live import LComp, LNode, refs
from grammps.planner.memo import ComponentCache, CostMemo
from grammps.planner.params import PlannerParams
from grammps.planner.progress import Progress
from grammps.planner.search import Search

__all__ = ["Point", "State", "build", "check", "costs_with", "known_goals", "remaining"]

Point: TypeAlias = tuple[float, float]
#: the planner's working state for one compiled mission
State: TypeAlias = tuple[Progress, CostMemo, ComponentCache, Reporter, Search]

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_Node: TypeAlias = SlotRef | tuple[str, int]  # a slot, or a barrier between parts of a ``->``


# -- the remaining mission -----------------------------------------------------------------


def remaining(progress: Progress) -> str | None:
    """The text of what is left of the mission (None: nothing is left).

    A visit that no robot is left to make cannot be written (a task needs a robot): a ``|``
    branch holding one is left out while another branch can be done, and a mandatory one is
    left out of the text (it was reported ``unreachable``, reason ``no robot left``).
    """
    live = progress.live()
    if live is None:
        return None
    expr, _ = _text_of(live)
    return None if expr is None else format_mission(expr)


def _text_of(n: LNode) -> tuple[Mission | None, bool]:
    """The mission of a live part, and whether it is whole (no visit left out)."""
    units: list[Mission] = []
    unit_of: dict[SlotRef, int] = {}
    whole = _units(n, units, unit_of)
    if not units:
        return None, False
    succ: dict[_Node, list[_Node]] = {}
    _order(n, succ, [0])
    order = _closure(succ, unit_of, len(units))
    return _series_parallel(list(range(len(units))), order, units), whole


def _visit(goal: str, robots: Sequence[str]) -> Task:
    team = make(Or, [Robot(r) for r in robots])
    return Task(team, Goal(goal))  # type: ignore[arg-type]


def _add(units: list[Mission], unit_of: dict[SlotRef, int], e: Mission, at: list[SlotRef]) -> None:
    for ref in at:
        unit_of[ref] = len(units)
    units.append(e)


def _units(n: LNode, units: list[Mission], unit_of: dict[SlotRef, int]) -> bool:
    """The units of the order under ``n`` (visits, and choices each as one); whether whole."""
    if isinstance(n, LComp):
        rs = n.refs
        goal = [n.comp.slots[i].goal for i in n.slots]
        if n.one_of:
            opts = [_visit(goal[k], n.robots[k]) for k in range(len(rs)) if n.robots[k]]
            if opts:
                _add(units, unit_of, _join(Or, opts), rs)
            return bool(opts)
        whole = True
        group_of = {k: j for j, grp in enumerate(n.groups) for opt in grp for k in opt}
        for k in range(len(rs)):  # in slot order, each choice group at its first slot
            j = group_of.get(k)
            if j is None and n.robots[k]:
                _add(units, unit_of, _visit(goal[k], n.robots[k]), [rs[k]])
            elif j is None:
                whole = False
            elif rs[k] not in unit_of and k == min(i for opt in n.groups[j] for i in opt):
                grp = n.groups[j]
                options = [_option(n, opt, goal) for opt in grp if all(n.robots[i] for i in opt)]
                if options:
                    _add(units, unit_of, _join(Or, options), [rs[i] for opt in grp for i in opt])
                else:
                    whole = False
        return whole
    if n.op == "or":
        branches = [_text_of(p) for p in n.parts]
        good = [e for e, ok in branches if ok and e is not None]
        if good:
            _add(units, unit_of, _join(Or, good), refs(n))
        return bool(good)
    oks = [_units(p, units, unit_of) for p in n.parts]
    return all(oks)


def _option(n: LComp, opt: Sequence[int], goal: Sequence[str]) -> Mission:
    """One option of a choice group: its visits in their order."""
    units = [_visit(goal[k], n.robots[k]) for k in opt]
    pos = {k: j for j, k in enumerate(opt)}
    succ: dict[_Node, list[_Node]] = {}
    for a, b in n.before:
        if a in pos and b in pos:
            succ.setdefault((0, pos[a]), []).append((0, pos[b]))
    order = _closure(succ, {(0, j): j for j in range(len(opt))}, len(opt))
    return _series_parallel(list(range(len(opt))), order, units)


def _order(n: LNode, succ: dict[_Node, list[_Node]], barrier: list[int]) -> None:
    """Every precedence under ``n`` as graph edges (a ``->`` through barrier nodes)."""
    if isinstance(n, LComp):
        rs = n.refs
        for a, b in n.before:
            succ.setdefault(rs[a], []).append(rs[b])
        return
    for p in n.parts:
        _order(p, succ, barrier)
    if n.op == "then":
        for p, q in zip(n.parts, n.parts[1:], strict=False):
            mid: _Node = ("then", barrier[0])
            barrier[0] += 1
            for x in refs(p):
                succ.setdefault(x, []).append(mid)
            succ[mid] = list(refs(q))
    for x, y in n.edges:
        succ.setdefault(x, []).append(y)


def _closure(
    succ: Mapping[_Node, list[_Node]], unit_of: Mapping[Any, int], n: int
) -> tuple[list[int], list[int]]:
    """Per unit, the units wholly after it and those wholly before it (bit sets), by the
    transitive closure of ``succ``."""
    nodes: dict[_Node, None] = dict.fromkeys(unit_of)
    for a, bs in succ.items():
        nodes[a] = None
        nodes.update(dict.fromkeys(bs))
    indeg = dict.fromkeys(nodes, 0)
    for bs in succ.values():
        for b in bs:
            indeg[b] += 1
    ready = [v for v, d in indeg.items() if d == 0]
    topo: list[_Node] = []
    while ready:
        v = ready.pop()
        topo.append(v)
        for w in succ.get(v, ()):
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    if len(topo) != len(nodes):  # pragma: no cover - the compiled form has no cycle
        raise ValueError("the mission's order has a cycle")
    reach: dict[_Node, int] = {}
    for v in reversed(topo):
        bits = 0
        for w in succ.get(v, ()):
            bits |= reach[w]
            u = unit_of.get(w)
            if u is not None:
                bits |= 1 << u
        reach[v] = bits
    reached = dict.fromkeys(topo, 0)  # the units before each node
    for v in topo:
        u = unit_of.get(v)
        bits = reached[v] | (0 if u is None else 1 << u)
        for w in succ.get(v, ()):
            reached[w] |= bits
    after, before = [0] * n, [0] * n
    for v, u in unit_of.items():
        after[u] |= reach[v]
        before[u] |= reached[v]
    return [a & ~(1 << u) for u, a in enumerate(after)], [
        b & ~(1 << u) for u, b in enumerate(before)
    ]


def _bits(mask: int) -> list[int]:
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


def _series_parallel(
    items: list[int], order: tuple[list[int], list[int]], units: Sequence[Mission]
) -> Mission:
    """The ``&`` / ``->`` tree over ``units`` whose order is ``order`` (series-parallel)."""
    after, before = order
    return _split(items, after, before, units)


def _split(
    items: list[int], after: list[int], before: list[int], units: Sequence[Mission]
) -> Mission:
    if len(items) == 1:
        return units[items[0]]
    mask = sum(1 << i for i in items)
    comps: list[int] = []
    left = mask
    while left:  # the parts no order connects: an ``&``
        comp = frontier = left & -left
        left ^= comp
        while frontier:
            low = frontier & -frontier
            frontier ^= low
            i = low.bit_length() - 1
            near = (after[i] | before[i]) & left
            left &= ~near
            comp |= near
            frontier |= near
        comps.append(comp)
    if len(comps) > 1:
        return _join(And, [_split(_bits(c), after, before, units) for c in comps])
    # blocks each wholly before the next: a ``->``
    order = sorted(items, key=lambda i: ((before[i] & mask).bit_count(), i))
    suffix = [0] * (len(order) + 1)
    for k in range(len(order) - 1, -1, -1):
        suffix[k] = suffix[k + 1] | (1 << order[k])
    blocks: list[list[int]] = []
    start, common = 0, -1
    for k in range(len(order) - 1):
        common &= after[order[k]]
        if common & suffix[k + 1] == suffix[k + 1]:
            blocks.append(order[start : k + 1])
            start, common = k + 1, -1
    blocks.append(order[start:])
    if len(blocks) == 1:  # pragma: no cover - an "N": the compiled form never has one
        raise ValueError("the order of the visits left is not series-parallel")
    return _join(Then, [_split(b, after, before, units) for b in blocks])


def _has_then(e: Mission | Any) -> bool:
    if isinstance(e, Then):
        return True
    return isinstance(e, And | Or) and any(_has_then(p) for p in e.parts)


def _join(op: type[And] | type[Or] | type[Then], parts: Sequence[Mission]) -> Mission:
    """``op`` over ``parts``, tasks of the same robots merged where the meaning allows: a
    single robot's tasks under any operator (consecutive ones under ``->``), a team's (a
    ``|`` of robots: one robot per goal) under ``&`` and ``|`` while no ``->`` is inside;
    under ``&``, then, tasks of the same goals for several robots (``(R1 & R2)(G)``)."""
    out: list[Mission | tuple[Any, list[Any]]] = []  # a part, or (robots, goals) of one task
    at: dict[Any, int] = {}
    for p in parts:
        if isinstance(p, Task):
            single = isinstance(p.robots, Robot)
            last = out[-1] if out else None
            if op is Then and single:
                if isinstance(last, tuple) and last[0] == p.robots:
                    last[1].append(p.goals)
                else:
                    out.append((p.robots, [p.goals]))
                continue
            if op is not Then and (single or not _has_then(p.goals)):
                k = at.get(p.robots)
                if k is None:
                    at[p.robots] = len(out)
                    out.append((p.robots, [p.goals]))
                else:
                    grp = out[k]
                    assert isinstance(grp, tuple)
                    grp[1].append(p.goals)
                continue
        out.append(p)
    tasks = [Task(x[0], make(op, x[1])) if isinstance(x, tuple) else x for x in out]  # type: ignore[arg-type]
    if op is not And:
        return make(op, tasks)  # type: ignore[return-value]
    teams: list[Mission | tuple[list[Any], Any]] = []  # a part, or (robots, goals) of one task
    by_goals: dict[Any, int] = {}
    for p in tasks:
        if isinstance(p, Task):
            k = by_goals.get(p.goals)
            if k is None:
                by_goals[p.goals] = len(teams)
                teams.append(([p.robots], p.goals))
            else:
                grp = teams[k]
                assert isinstance(grp, tuple)
                grp[0].append(p.robots)
            continue
        teams.append(p)
    merged = [Task(make(And, x[0]), x[1]) if isinstance(x, tuple) else x for x in teams]  # type: ignore[arg-type]
    return make(And, merged)  # type: ignore[return-value]


# -- reading an amendment --------------------------------------------------------------------


def known_goals(
    costs: TravelCosts, plannable: Plannable, goals: Mapping[str, Point | None] | None
) -> dict[str, Point | None]:
    """The goals an amendment may name, with their positions where known: ``goals`` if given,
    else the cost provider's (a ``goals`` mapping, as straight lines and path planners have),
    and the mission's own (position unknown when the costs are a table)."""
    out: dict[str, Point | None] = {}
    given = goals if goals is not None else getattr(costs, "goals", None)
    if isinstance(given, Mapping):
        for name, xy in given.items():
            out[str(name)] = None if xy is None else (float(xy[0]), float(xy[1]))
    for g in plannable.goals:
        out.setdefault(g, None)
    return out


def check(
    text: str,
    robots: Collection[str],
    failed: Collection[str],
    known: Mapping[str, Point | None],
    new: Mapping[str, Sequence[float]],
    source: str = "<mission>",
) -> tuple[Mission, dict[str, Point | None]]:
    """Read an amendment: its mission, and the goals known after it.

    Raises :class:`~grammps.errors.InputError`, as the command line does for a mission: the
    text does not parse or names an unknown robot or goal (the parser's own message), names a
    failed robot, or a new goal is not a valid name, has no finite position, or is a known goal
    given another position.
    """
    goals = dict(known)
    for name, xy in new.items():
        if not (isinstance(name, str) and _NAME.match(name)) or name in RESERVED_WORDS:
            raise InputError(f"{source}: {name!r} is not a valid goal name")
        pos = (math.nan, math.nan)
        try:
            parts = [] if isinstance(xy, str | bytes) else list(xy)
            numbers = len(parts) == 2 and not any(isinstance(c, bool | str) for c in parts)
            if numbers:
                pos = (float(parts[0]), float(parts[1]))
            ok = numbers and all(math.isfinite(c) for c in pos)
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise InputError(f"{source}: goal {name!r}: position must be two finite numbers")
        if name in goals and goals[name] != pos:
            old = goals[name]
            where = "at no position" if old is None else f"at ({old[0]:g}, {old[1]:g})"
            raise InputError(
                f"{source}: goal {name!r} is known {where}: an amendment cannot move it "
                f"(given ({pos[0]:g}, {pos[1]:g})); give the new spot another name"
            )
        goals[name] = pos
    mission = parse_mission(text, robots=list(robots), goals=list(goals), source=source)
    _no_failed(mission, text, failed, [r for r in robots if r not in failed], source)
    return mission, goals


def _no_failed(
    mission: Mission, text: str, failed: Collection[str], left: Sequence[str], source: str
) -> None:
    stack: list[Any] = [mission]
    while stack:
        e = stack.pop()
        if isinstance(e, Robot):
            if e.name in failed:
                sp = e.span
                line = 1 if sp is None else sp.line
                lines = text.splitlines() or [""]
                raise MissionNameError(
                    f"robot {e.name!r} has failed",
                    name=e.name,
                    role="robot",
                    source=source,
                    line=line,
                    column=1 if sp is None else sp.column,
                    end_column=None if sp is None else sp.end_column,
                    line_text=lines[min(line, len(lines)) - 1],
                    hint="the robots left: " + (", ".join(left) or "none"),
                )
        elif isinstance(e, Task):
            stack.extend((e.goals, e.robots))
        elif isinstance(e, And | Or | Then):
            stack.extend(reversed(e.parts))


def costs_with(costs: TravelCosts, new: Mapping[str, Point | None]) -> TravelCosts:
    """``costs``, extended by the goals in ``new`` it does not price yet (straight lines
    only: any other provider must be given with them)."""
    have = getattr(costs, "goals", None)
    missing = {g: xy for g, xy in new.items() if not isinstance(have, Mapping) or g not in have}
    if not missing:
        return costs
    if isinstance(costs, EuclideanCosts) and all(xy is not None for xy in missing.values()):
        return EuclideanCosts(costs.robots, {**costs.goals, **missing}, costs.speeds)  # type: ignore[dict-item]
    raise ValueError(f"new goals {sorted(missing)}: give a cost provider that prices them")


def build(
    plannable: Plannable,
    robots: Sequence[str],
    costs: TravelCosts,
    metric: Metric,
    params: PlannerParams,
    failed: Collection[str] = (),
) -> State:
    """The planner's working state for ``plannable``: its progress (``failed`` robots out),
    the cost memo, the component cache, the reporter and the search over them."""
    missing = [r for r in plannable.robots if r not in robots]
    if missing:
        raise ValueError(f"the mission names robots not in the team: {missing}")
    progress = Progress(plannable)
    progress.failed.update(failed)
    memo = CostMemo(costs, list(robots), progress.goal)
    cache = ComponentCache()
    reporter = Reporter(progress)
    return progress, memo, cache, reporter, Search(progress, memo, cache, reporter, metric, params)
