"""Stopping rules: when a heuristic search stops before its time is up.

The planner's time limit is a budget: a search runs until its deadline unless it has proved its
answer optimal, or a *stopping rule* says that more search will not pay. A rule is asked, after
each chunk of work, with the numbers that describe the search's progress — seconds used, seconds
since the best answer last improved, and the budget — and answers whether to stop now. It holds
no state (the search keeps the clock), so one frozen rule serves every search of a plan, the
component searches (each against its own share of the time) and the whole-mission search
(against the plan's time limit).

>>> rule = NoImprovement(0.5)
>>> rule.should_stop(elapsed=3.0, stalled=2.0, budget=10.0)
False
>>> rule.should_stop(elapsed=7.0, stalled=5.0, budget=10.0)
True
>>> UseBudget().should_stop(elapsed=9.9, stalled=9.9, budget=10.0)
False
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

__all__ = ["DEFAULT_STOPPING", "NoImprovement", "StoppingRule", "UseBudget", "check_rule"]


@runtime_checkable
class StoppingRule(Protocol):
    """Decides whether a search stops before its deadline.

    Every implementation keeps these semantics: ``should_stop`` is a pure function of its
    arguments (the same numbers always give the same answer, so plans stay reproducible for a
    seed when the time limit does not cut them); it is asked only while time is left, never
    when the search has proved its answer (that stops it anyway); answering ``False`` forever
    makes the search use its whole budget.
    """

    def should_stop(self, elapsed: float, stalled: float, budget: float) -> bool:
        """Whether to stop now.

        Parameters
        ----------
        elapsed
            Seconds the search has run.
        stalled
            Seconds since its best answer last improved (``elapsed`` when it never did).
        budget
            Seconds the search was given.
        """
        ...


@dataclass(frozen=True)
class NoImprovement:
    """Stop when the best answer has not improved for a share of the budget.

    Parameters
    ----------
    fraction
        Stop once ``stalled >= fraction * budget`` (in ``(0, 1]``; 1 never stops early).
    min_seconds
        ... and at least this long (so a tiny budget still gets a real attempt).
    """

    fraction: float = 0.5
    min_seconds: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.fraction, int | float) and 0 < self.fraction <= 1):
            raise ValueError("NoImprovement.fraction must lie in (0, 1]")
        if not (isinstance(self.min_seconds, int | float) and 0 <= self.min_seconds < math.inf):
            raise ValueError("NoImprovement.min_seconds must be a finite number >= 0")

    def should_stop(self, elapsed: float, stalled: float, budget: float) -> bool:
        """``stalled >= max(fraction * budget, min_seconds)``."""
        return stalled >= max(self.fraction * budget, self.min_seconds)


@dataclass(frozen=True)
class UseBudget:
    """Never stop early: every search runs to its deadline (unless proved optimal)."""

    def should_stop(self, elapsed: float, stalled: float, budget: float) -> bool:
        """Always ``False``."""
        return False


#: The planner's default: stop a search whose best has not improved for half its budget.
DEFAULT_STOPPING = NoImprovement(0.5)


def check_rule(rule: object) -> None:
    """Raise ``ValueError`` unless ``rule`` implements :class:`StoppingRule`."""
    if not isinstance(rule, StoppingRule):
        raise ValueError(
            f"a stopping rule needs a should_stop(elapsed, stalled, budget) method, not "
            f"{type(rule).__name__}"
        )
