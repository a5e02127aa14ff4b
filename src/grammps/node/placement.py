"""Where each goal's path planner runs: goals placed on robots in proportion to ``compute``.

Every node computes the same placement from the scenario (goals in file order, robots in the
mission's robot order with their declared ``compute``) and the mission state's ``failed`` list
(in the order the robots failed), so no placement goes over the wire.

The rule, exact (rational arithmetic, ties to the earlier robot):

1. With every robot of the scenario up, the goals are dealt one by one, in order, each to the
   robot furthest below its ideal share ``n * c_i / C`` (``n`` goals, ``C`` the total compute
   of the robots up): the robot with the largest ``ideal - held``.
2. When a robot fails, only its goals move: they are dealt, in goal order, the same way among
   the robots still up, against the survivors' new ideal shares. A survivor keeps every goal it
   held.

So a robot that joins the failed list gives away its goals and nobody else's change, and each
robot up holds within one goal of its ideal share (``|held - ideal| < 1``: a property test
checks it over random teams, capacities and failure orders). A robot taken back in (its name
gone from ``failed``) gets its share back as if it had never failed: the placement is a
function of the failed list.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction

__all__ = ["failure_order", "hosted", "ideal_shares", "place"]


def _deal(
    goals: Iterable[str],
    held: dict[str, int],
    up: Sequence[str],
    compute: Mapping[str, Fraction],
    n: int,
    into: dict[str, str],
) -> None:
    """Deal ``goals`` one by one to the robot of ``up`` furthest below its ideal share."""
    total = sum(compute[r] for r in up)
    ideal = {r: n * compute[r] / total for r in up}
    for g in goals:
        best = max(up, key=lambda r: (ideal[r] - held[r], -up.index(r)))
        into[g] = best
        held[best] += 1


def place(
    goals: Sequence[str], compute: Mapping[str, float], failed: Iterable[str] = ()
) -> dict[str, str]:
    """Goal -> the robot whose node hosts its path planner.

    Parameters
    ----------
    goals
        Every goal of the scenario, in file order.
    compute
        Robot -> its declared ``compute`` (> 0), in the mission's robot order (the tie order).
    failed
        The failed robots in the order they failed (the mission state's ``failed``); unknown
        names and repeats are ignored.

    Returns
    -------
    dict
        Goal -> robot, for every goal while any robot is up; empty when every robot failed.

    >>> place(["G1", "G2", "G3"], {"R1": 1.0, "R2": 2.0})
    {'G1': 'R2', 'G2': 'R1', 'G3': 'R2'}
    >>> place(["G1", "G2", "G3"], {"R1": 1.0, "R2": 2.0}, ["R1"])
    {'G1': 'R2', 'G2': 'R2', 'G3': 'R2'}
    """
    order = list(compute)
    caps = {r: Fraction(float(c)) for r, c in compute.items()}
    if any(c <= 0 for c in caps.values()):
        raise ValueError("every robot's compute must be > 0")
    n = len(goals)
    out: dict[str, str] = {}
    if not order:
        return out
    held = dict.fromkeys(order, 0)
    _deal(goals, held, order, caps, n, out)
    up = list(order)
    for f in dict.fromkeys(failed):
        if f not in up:
            continue
        up.remove(f)
        moving = [g for g in goals if out[g] == f]
        held[f] = 0
        if not up:
            return {}
        _deal(moving, held, up, caps, n, out)
    return out


def failure_order(failed: Sequence[str], failed_times: Sequence[float]) -> list[str]:
    """The failed robots in the order they failed, from a mission state's ``failed`` (listed in
    the robot order) and ``failed_times``: by time, ties in the listed order.

    >>> failure_order(["R1", "R2", "R3"], [30.0, 12.5, 30.0])
    ['R2', 'R1', 'R3']
    """
    if len(failed) != len(failed_times):
        raise ValueError(f"{len(failed)} failed robots but {len(failed_times)} failure times")
    ranked = sorted(range(len(failed)), key=lambda i: (float(failed_times[i]), i))
    return list(dict.fromkeys(failed[i] for i in ranked))


def hosted(placement: Mapping[str, str], robot: str) -> list[str]:
    """The goals whose planners ``robot`` hosts, in goal order.

    >>> hosted({"G1": "R2", "G2": "R1", "G3": "R2"}, "R2")
    ['G1', 'G3']
    """
    return [g for g, r in placement.items() if r == robot]


def ideal_shares(n: int, compute: Mapping[str, float], up: Iterable[str]) -> dict[str, float]:
    """Each robot of ``up``'s ideal number of the ``n`` goals: ``n * c / C``.

    >>> ideal_shares(3, {"R1": 1.0, "R2": 2.0}, ["R1", "R2"])
    {'R1': 1.0, 'R2': 2.0}
    """
    live = list(dict.fromkeys(up))
    total = sum(compute[r] for r in live)
    return {r: n * compute[r] / total for r in live}
