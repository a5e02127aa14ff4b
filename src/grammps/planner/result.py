"""What the mission planner produces: plans and events (plain, JSON-able data)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from grammps.mission.plannable import SlotRef

__all__ = ["Event", "EventKind", "Plan", "Unreachable"]


class EventKind(StrEnum):
    """Kinds of planner event."""

    PLAN = "plan"
    ASSIGN = "assign"
    GOAL_REACHED = "goal_reached"
    WAITING = "waiting"
    ROBOT_FAILED = "robot_failed"
    REASSIGNED = "reassigned"
    UNREACHABLE = "unreachable"
    REACHABLE_AGAIN = "reachable_again"
    MISSION_COMPLETE = "mission_complete"
    AMENDED = "amended"


@dataclass(frozen=True)
class Event:
    """Something the operator, a log or a figure may want to know."""

    kind: EventKind
    data: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data: ``{"event": kind, **data}``."""
        return {"event": self.kind.value, **self.data}


@dataclass(frozen=True)
class Unreachable:
    """A mandatory visit that nothing can make: the goal, and the mission clause it is in."""

    goal: str
    clause: str
    reason: str = "unreachable"

    def to_dict(self) -> dict[str, str]:
        """Plain data."""
        return {"goal": self.goal, "clause": self.clause, "reason": self.reason}


@dataclass(frozen=True)
class Plan:
    """A plan: each robot's route (goal names in order) and completion times, and its cost.

    ``cost`` is ``None`` when a mandatory goal is unreachable; the feasible rest is still given
    in ``routes``. ``optimal`` is true only when the search proved the optimum.
    """

    routes: dict[str, list[str]]
    times: dict[str, list[float]]
    cost: float | None
    makespan: float
    travel: float
    optimal: bool
    unreachable: tuple[Unreachable, ...] = ()
    plan_seconds: float = 0.0
    slots: dict[str, list[SlotRef]] = field(default_factory=dict, repr=False)

    @property
    def feasible(self) -> bool:
        """True when every mandatory goal is in the plan."""
        return self.cost is not None

    def next_goals(self) -> dict[str, str | None]:
        """Each robot's next goal (None when it has nothing to do)."""
        return {r: (rt[0] if rt else None) for r, rt in self.routes.items()}

    def to_dict(self, mission: str, metric: str) -> dict[str, Any]:
        """The plan JSON of the interfaces spec."""
        d: dict[str, Any] = {
            "mission": mission,
            "metric": metric,
            "cost": None if self.cost is None or math.isinf(self.cost) else self.cost,
            "optimal": self.optimal,
            "routes": self.routes,
            "times": self.times,
            "plan_seconds": self.plan_seconds,
            "makespan": self.makespan,
            "travel": self.travel,
        }
        if self.unreachable or self.cost is None:
            d["unreachable"] = [u.goal for u in self.unreachable]
            d["unreachable_detail"] = [u.to_dict() for u in self.unreachable]
        return d
