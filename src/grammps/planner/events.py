"""The events the mission planner reports, built in one place.

:class:`Reporter` remembers which visits it has reported unreachable, so that each plan reports
only what changed (newly unreachable, reachable again); the functions below build the events of
the planner's life cycle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from grammps.mission.plannable import SlotRef
from grammps.planner.progress import Progress
from grammps.planner.result import Event, EventKind, Plan, Unreachable

__all__ = [
    "Reporter",
    "amended",
    "goal_reached",
    "mission_complete",
    "robot_failed",
    "waiting",
]


class Reporter:
    """Unreachable visits and what changed about them since the last report."""

    def __init__(self, progress: Progress) -> None:
        self._progress = progress
        self._reported: set[Unreachable] = set()

    def unreachable(self, ref: SlotRef, reason: str = "unreachable") -> Unreachable:
        """Slot ``ref`` cannot be made (``no robot left`` when every robot of it failed)."""
        pg = self._progress
        if not pg.robots_left(ref):
            reason = "no robot left"
        return Unreachable(pg.goal(ref), pg.clause(ref), reason)

    def changes(self, plan: Plan) -> list[Event]:
        """Events for visits newly unreachable, or reachable again, since the last call."""
        now = set(plan.unreachable)
        events = [
            Event(EventKind.UNREACHABLE, u.to_dict())
            for u in plan.unreachable
            if u not in self._reported
        ]
        events += [Event(EventKind.REACHABLE_AGAIN, u.to_dict()) for u in self._reported - now]
        self._reported = now
        return events


def goal_reached(robot: str, goal: str, time_: float | None) -> Event:
    """``robot`` made its visit to ``goal``."""
    return Event(EventKind.GOAL_REACHED, {"robot": robot, "goal": goal, "time": time_})


def waiting(robot: str, goal: str, time_: float | None) -> Event:
    """``robot`` stands on ``goal`` but its visit must wait for others first."""
    return Event(EventKind.WAITING, {"robot": robot, "goal": goal, "time": time_})


def mission_complete(time_: float | None) -> Event:
    """Nothing of the mission is left."""
    return Event(EventKind.MISSION_COMPLETE, {"time": time_})


def robot_failed(robot: str, time_: float | None, unfinished: Sequence[str]) -> Event:
    """``robot`` is out, with the goals it had still to visit."""
    return Event(
        EventKind.ROBOT_FAILED, {"robot": robot, "time": time_, "unfinished": list(unfinished)}
    )


def amended(
    mission: str,
    before: str | None,
    goals: Mapping[str, tuple[float, float] | None],
    time_: float | None,
) -> Event:
    """The mission ``mission`` replaced what was left (``before``, as text; None: nothing),
    bringing the new ``goals`` (name -> position)."""
    return Event(
        EventKind.AMENDED,
        {
            "time": time_,
            "mission": mission,
            "before": before,
            "goals": [
                {"name": g, "position": None if xy is None else list(xy)} for g, xy in goals.items()
            ],
        },
    )
