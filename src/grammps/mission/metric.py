"""Mission metrics and the travel-cost protocol they are computed from.

The cost of an execution (``../spec/mission-language.md``) is ``alpha * minmax + beta * sum``:

* ``minmax`` (time-like, the default): the latest completion time of any visit, waits included;
* ``sum`` (distance-like): the sum of all robots' travel times, waits excluded;
* ``weighted:A,B``: ``A * minmax + B * sum``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from grammps.errors import InputError

__all__ = ["INF", "Metric", "TravelCosts"]

INF = math.inf


@runtime_checkable
class TravelCosts(Protocol):
    """Path costs and speeds: everything the meaning of a mission needs to know of the world.

    Costs are path lengths (``inf`` when unreachable); a leg takes ``cost / speed(robot)``.
    """

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """Cost from the robot's current position to the goal."""
        ...

    def goal_to_goal(self, a: str, b: str) -> float:
        """Cost from goal ``a`` to goal ``b`` (0 when ``a == b``)."""
        ...

    def speed(self, robot: str) -> float:
        """The robot's speed (cost units per time unit), > 0."""
        ...


@dataclass(frozen=True)
class Metric:
    """``alpha * makespan + beta * total travel time``."""

    alpha: float = 1.0
    beta: float = 0.0

    def __post_init__(self) -> None:
        for v in (self.alpha, self.beta):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError("metric weights must be finite and >= 0")
        if self.alpha == 0 and self.beta == 0:
            raise ValueError("metric weights must not both be 0")

    @classmethod
    def parse(cls, text: str) -> Metric:
        """Read ``minmax``, ``sum`` or ``weighted:A,B``; raise :class:`InputError` otherwise."""
        t = text.strip().lower()
        if t == "minmax":
            return cls(1.0, 0.0)
        if t == "sum":
            return cls(0.0, 1.0)
        if t.startswith("weighted:") or t.startswith("weighted "):
            body = t[len("weighted") + 1 :].replace(" ", ",")
            pieces = [p for p in body.split(",") if p]
            try:
                a, b = (float(p) for p in pieces)
                return cls(a, b)
            except ValueError:
                pass
        raise InputError(
            f"unknown metric {text!r}: expected 'minmax', 'sum' or 'weighted:A,B' "
            "with two non-negative numbers A and B, not both 0"
        )

    @property
    def name(self) -> str:
        """The canonical spelling, as :meth:`parse` reads it."""
        if (self.alpha, self.beta) == (1.0, 0.0):
            return "minmax"
        if (self.alpha, self.beta) == (0.0, 1.0):
            return "sum"
        return f"weighted:{self.alpha:g},{self.beta:g}"

    def cost(self, makespan: float, total_travel: float) -> float:
        """The metric's value for an execution with this makespan and total travel time."""
        c = 0.0
        if self.alpha:
            c += self.alpha * makespan
        if self.beta:
            c += self.beta * total_travel
        return c
