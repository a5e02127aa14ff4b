"""Unreachable slots and what the plan leaves out because of them.

A slot is *dead* when no robot that may make it can reach its goal, directly or by way of other
goals (:func:`dead_slots`). :func:`prune` takes out what cannot be done: the ``|`` branches that
are infeasible where another is feasible, else the dead slots themselves (reported), and
:func:`feasible` says whether a live part can be done whole.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from grammps.mission.plannable import SlotRef
from grammps.planner import gtsp as choice_solvers
from grammps.planner.live import LComp, LGroup, LNode, refs, robots_of

__all__ = ["dead_slots", "feasible", "prune"]


def dead_slots(
    n: LNode,
    goal: Callable[[SlotRef], str],
    rg: Callable[[str, str], float],
    gg: Callable[[str, str], float],
) -> set[SlotRef]:
    """Slots of ``n`` that no eligible robot can reach, directly or by way of other goals
    (``rg``, ``gg``: robot-to-goal and goal-to-goal costs; each goal pair is asked once).

    A robot passes only through the goals it visits, so its way to a goal may lead only
    through the goals of slots it may make: with path costs that obey the triangle inequality
    this changes nothing, but explicit cost tables need not obey it (``R2`` may have no path
    to ``G3`` although ``G1``, which only ``R1`` visits, has one).
    """
    slot_robots = robots_of(n)
    goals_of: dict[str, list[str]] = {}
    for s, rs in slot_robots.items():
        for r in rs:
            goals_of.setdefault(r, []).append(goal(s))
    reach: dict[str, set[str]] = {}
    for r, mine in goals_of.items():
        goals = list(dict.fromkeys(mine))
        seen = {g for g in goals if math.isfinite(rg(r, g))}
        unseen = [g for g in goals if g not in seen]
        frontier = list(seen)
        while frontier and unseen:  # each goal pair is looked at once at most
            a = frontier.pop()
            left = []
            for b in unseen:
                if math.isfinite(gg(a, b)):
                    seen.add(b)
                    frontier.append(b)
                else:
                    left.append(b)
            unseen = left
        reach[r] = seen
    return {s for s, rs in slot_robots.items() if not any(goal(s) in reach[r] for r in rs)}


def prune(n: LNode, dead: set[SlotRef], dropped: list[SlotRef]) -> LNode | None:
    """Take out what cannot be done: infeasible ``|`` branches where another is feasible,
    else the unreachable slots themselves (recorded in ``dropped``)."""
    if isinstance(n, LComp):
        alive = [k for k, ref in enumerate(n.refs) if ref not in dead]
        if n.one_of:
            if alive:
                keep = alive
            else:
                dropped.extend(n.refs)
                return None
        elif n.groups:
            dead_at = {k for k, ref in enumerate(n.refs) if ref in dead}
            keep, left, lost = choice_solvers.prune_choices(len(n.refs), n.groups, dead_at)
            dropped.extend(n.refs[k] for k in lost)
        else:
            dropped.extend(ref for ref in n.refs if ref in dead)
            keep = alive
        if not keep:
            return None
        pos = {k: j for j, k in enumerate(keep)}
        return LComp(
            n.comp,
            [n.slots[k] for k in keep],
            [n.robots[k] for k in keep],
            [(pos[a], pos[b]) for a, b in n.before if a in pos and b in pos],
            n.one_of,
            [[[pos[k] for k in o] for o in grp] for grp in left] if n.groups else [],
        )
    if n.op == "or":
        ok = [p for p in n.parts if feasible(p, dead)]
        candidates = ok or n.parts
        parts = []
        for p in candidates:
            sub: list[SlotRef] = []
            q = prune(p, dead, sub)
            if q is not None:
                parts.append(q)
            if not ok:
                dropped.extend(sub)
        dropped[:] = list(dict.fromkeys(dropped))
        if not parts:
            return None
        return parts[0] if len(parts) == 1 else LGroup("or", parts, n.node)
    kept = [q for q in (prune(p, dead, dropped) for p in n.parts) if q is not None]
    if not kept:
        return None
    if len(kept) == 1:
        return kept[0]
    alive_refs = set().union(*(set(refs(q)) for q in kept))
    edges = [(a, b) for a, b in n.edges if a in alive_refs and b in alive_refs]
    return LGroup(n.op, kept, n.node, edges)


def feasible(n: LNode, dead: set[SlotRef]) -> bool:
    """Whether ``n`` can be done without any of the ``dead`` slots."""
    if isinstance(n, LComp):
        rs = n.refs
        if n.one_of:
            return any(r not in dead for r in rs)
        if n.groups:
            _, _, lost = choice_solvers.prune_choices(
                len(rs), n.groups, {k for k, r in enumerate(rs) if r in dead}
            )
            return not lost
        return all(r not in dead for r in rs)
    if n.op == "or":
        return any(feasible(p, dead) for p in n.parts)
    return all(feasible(p, dead) for p in n.parts)
