"""Mission metrics and the travel-cost protocol they are computed from.

The cost of an execution (``../spec/mission-language.md``) is ``alpha * minmax + beta * sum``:

* ``minmax`` (time-like, the default): the latest completion time of any visit, waits included;
* ``sum`` (distance-like): the sum of all robots' travel times, waits excluded;
* ``weighted:A,B``: ``A * minmax + B * sum``, with ``0 <= A, B <= MAX_WEIGHT``, not both 0.

Weights are bounded so that a weighted cost never overflows (a weight near ``1e308`` would make
every cost ``inf``, and every plan look infeasible).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from grammps.errors import InputError

__all__ = ["INF", "MAX_WEIGHT", "Metric", "TravelCosts"]

INF = math.inf

#: the largest weight of a ``weighted:A,B`` metric
MAX_WEIGHT = 1e6


def _g(x: float) -> str:
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _shown(text: str) -> str:
    return repr(text if len(text) <= 60 else text[:57] + "...")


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
        problem = self._problem(self.alpha, self.beta)
        if problem is not None:
            raise ValueError(problem)

    @staticmethod
    def _problem(alpha: float, beta: float) -> str | None:
        """What is wrong with these weights, or None."""
        for label, v in (("A", alpha), ("B", beta)):
            if isinstance(v, bool) or not isinstance(v, int | float):
                return f"metric weight {label} must be a number, not {v!r}"
            if not math.isfinite(v):
                return f"metric weight {label} must be a finite number, not {v}"
            if not 0 <= v <= MAX_WEIGHT:
                return f"metric weight {label} must be in [0, {_g(MAX_WEIGHT)}], not {_g(v)}"
        if alpha == 0 and beta == 0:
            return "metric weights A and B must not both be 0"
        return None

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
            weights: list[float] = []
            for p in pieces:
                try:
                    weights.append(float(p))
                except ValueError:
                    break
            if len(weights) == 2 == len(pieces):
                problem = cls._problem(*weights)
                if problem is not None:
                    raise InputError(f"metric {_shown(text)}: {problem}")
                return cls(*weights)
        raise InputError(
            f"unknown metric {_shown(text)}: expected 'minmax', 'sum' or 'weighted:A,B' "
            f"with two numbers A and B in [0, {_g(MAX_WEIGHT)}], not both 0"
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
