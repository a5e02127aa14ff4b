"""What an infeasible plan sets aside so that the rest of the mission is still planned.

Every slot may be reachable on its own while the plan is not feasible: a goal reached only by
way of one that must come after it, or goals that cannot all be driven to in one route.
:func:`set_aside` finds a few slots to leave out (one, where one will do). The parts of an
``&`` share no robot, so each infeasible part is mended on its own and a feasible part is never
touched.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from grammps.mission.plannable import SlotRef
from grammps.planner.live import LGroup, LNode, refs, robots_of
from grammps.planner.prune import prune

__all__ = ["MAX_TRIES", "set_aside"]

#: Most searches one infeasible part spends looking for the fewest slots to set aside.
MAX_TRIES = 24


def set_aside(
    live: LNode,
    dead: set[SlotRef],
    works: Callable[[LNode], bool],
    direct: Callable[[SlotRef, list[str]], bool],
    deadline: float,
) -> set[SlotRef] | None:
    """The slots to set aside (beyond ``dead``) so that ``live`` can be planned, or None.

    Parameters
    ----------
    live
        The live mission.
    dead
        Slots already known unreachable.
    works
        Whether a plan of a node alone, from the robots' present states, is feasible.
    direct
        Whether one of the given robots reaches the slot's goal directly (not only by way of
        other goals).
    deadline
        ``time.perf_counter()`` past which no more is tried (None is returned).

    In a part, the slots no robot reaches directly (detours) are tried first, in the mission's
    order, then the others from the last; each alone, then the first ones together — at most
    :data:`MAX_TRIES` searches a part. A part that cannot be mended is set aside whole.
    """
    pruned = prune(live, dead, []) if dead else live
    if pruned is None:
        return None
    parts = (
        pruned.parts
        if isinstance(pruned, LGroup) and pruned.op == "and" and not pruned.edges
        else [pruned]
    )
    extra: set[SlotRef] = set()
    for part in parts:
        if works(part):
            continue
        if time.perf_counter() >= deadline:
            return None  # out of time: no guess at what to set aside
        extra |= _mend(part, works, direct, deadline)
    return extra


def _mend(
    part: LNode,
    works: Callable[[LNode], bool],
    direct: Callable[[SlotRef, list[str]], bool],
    deadline: float,
) -> set[SlotRef]:
    """Slots of an infeasible ``part`` whose removal makes it feasible: a single slot where
    one will do, else the first candidates together, else the whole part."""
    rs = robots_of(part)
    order = refs(part)
    far = [r for r in order if not direct(r, rs[r])]
    cands = far + [r for r in reversed(order) if r not in set(far)]
    trials = [{c} for c in cands] + [set(cands[: k + 1]) for k in range(1, len(cands))]
    for extra in trials[:MAX_TRIES]:
        if time.perf_counter() >= deadline:
            break
        rest = prune(part, extra, [])
        if rest is None or works(rest):
            return extra
    return set(order)
