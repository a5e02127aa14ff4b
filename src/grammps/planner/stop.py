"""Stopping criteria: when a search stops.

One criterion object serves every solver (``solve_tsp``, ``solve_mtsp``, their closed forms,
the component solvers and the mission planner through ``PlannerParams.stopping``), as PyVRP's
``pyvrp.stop``. A criterion is asked, after each chunk of work, with the numbers that describe
the search's progress — seconds used, seconds since the best answer last improved, the budget
in seconds, iterations done and iterations since the best last improved — and answers whether
to stop now. It holds no state (the search keeps the clock and the counts), so one frozen
criterion serves every search of a plan.

Criteria combine with ``|`` (stop when any says so; :class:`MultipleCriteria`):

* :class:`MaxRuntime` — a wall-clock cap, in seconds;
* :class:`MaxIterations` — an iteration cap (deterministic);
* :class:`NoImprovement` — no better answer for a share of the budget (``fraction``, seconds)
  or for a number of iterations (``iterations``, deterministic);
* :class:`UseBudget` — never stop early.

A criterion without a time-based part (:func:`is_deterministic`: built only of
:class:`MaxIterations` and ``NoImprovement(iterations=...)``) makes a solver's heuristic search
reproducible whatever the machine load: it runs by iteration counts alone, never by the clock.

>>> rule = NoImprovement(0.5)
>>> rule.should_stop(elapsed=3.0, stalled=2.0, budget=10.0)
False
>>> rule.should_stop(elapsed=7.0, stalled=5.0, budget=10.0)
True
>>> UseBudget().should_stop(elapsed=9.9, stalled=9.9, budget=10.0)
False
>>> crit = MaxIterations(1000) | NoImprovement(iterations=200)
>>> crit.should_stop(1.0, 0.5, 10.0, iterations=400, stalled_iterations=200)
True
>>> is_deterministic(crit), limits(crit)
(True, Limits(seconds=None, iterations=1000, stall_iterations=200))
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from typing import Protocol, cast, runtime_checkable

__all__ = [
    "DEFAULT_STOPPING",
    "Limits",
    "MaxIterations",
    "MaxRuntime",
    "MultipleCriteria",
    "NoImprovement",
    "StoppingCriterion",
    "StoppingRule",
    "UseBudget",
    "check_rule",
    "is_deterministic",
    "limits",
]


@runtime_checkable
class StoppingRule(Protocol):
    """Decides whether a search stops.

    Every implementation keeps these semantics: ``should_stop`` is a pure function of its
    arguments (the same numbers always give the same answer, so plans stay reproducible for a
    seed when the clock does not decide); it is not asked once the search has proved its answer
    (that stops it anyway); answering ``False`` forever makes the search use its whole budget.
    """

    def should_stop(
        self,
        elapsed: float,
        stalled: float,
        budget: float,
        *,
        iterations: int = 0,
        stalled_iterations: int = 0,
    ) -> bool:
        """Whether to stop now.

        Parameters
        ----------
        elapsed
            Seconds the search has run.
        stalled
            Seconds since its best answer last improved (``elapsed`` when it never did).
        budget
            Seconds the search was given (``inf``: no time limit).
        iterations
            Iterations the search has done (a solver's own unit: ILS kicks, annealing moves,
            rounds of the whole-mission search).
        stalled_iterations
            Iterations since its best answer last improved.
        """
        ...


#: The name PyVRP uses for the same protocol.
StoppingCriterion = StoppingRule


class _Combinable:
    """``a | b``: stop when either criterion says so."""

    def __or__(self, other: StoppingRule) -> MultipleCriteria:
        check_rule(other)
        me = cast(StoppingRule, self)
        return MultipleCriteria(_parts(me) + _parts(other))


@dataclass(frozen=True)
class MaxRuntime(_Combinable):
    """Stop once the search has run ``seconds`` (a wall-clock cap: not reproducible)."""

    seconds: float

    def __post_init__(self) -> None:
        s = self.seconds
        if isinstance(s, bool) or not isinstance(s, int | float) or not 0 < s < math.inf:
            raise ValueError("MaxRuntime.seconds must be a positive finite number")

    def should_stop(
        self,
        elapsed: float,
        stalled: float,
        budget: float,
        *,
        iterations: int = 0,
        stalled_iterations: int = 0,
    ) -> bool:
        """``elapsed >= seconds``."""
        return elapsed >= self.seconds


@dataclass(frozen=True)
class MaxIterations(_Combinable):
    """Stop after ``iterations`` iterations (deterministic)."""

    iterations: int

    def __post_init__(self) -> None:
        n = self.iterations
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError("MaxIterations.iterations must be an integer >= 1")

    def should_stop(
        self,
        elapsed: float,
        stalled: float,
        budget: float,
        *,
        iterations: int = 0,
        stalled_iterations: int = 0,
    ) -> bool:
        """``iterations >= self.iterations``."""
        return iterations >= self.iterations


@dataclass(frozen=True)
class NoImprovement(_Combinable):
    """Stop when the best answer has not improved for a while.

    Parameters
    ----------
    fraction
        Stop once ``stalled >= fraction * budget`` seconds (in ``(0, 1]``; 1 never stops
        early). ``None``: not by time. When neither ``fraction`` nor ``iterations`` is given,
        ``fraction`` is 0.5.
    min_seconds
        ... and at least this long (so a tiny budget still gets a real attempt).
    iterations
        Stop once ``stalled_iterations >= iterations`` (deterministic). ``None``: not by
        count.
    """

    fraction: float | None = None
    min_seconds: float = 0.0
    iterations: int | None = None

    def __post_init__(self) -> None:
        if self.fraction is None and self.iterations is None:
            object.__setattr__(self, "fraction", 0.5)
        f = self.fraction
        if f is not None and not (
            not isinstance(f, bool) and isinstance(f, int | float) and 0 < f <= 1
        ):
            raise ValueError("NoImprovement.fraction must lie in (0, 1]")
        s = self.min_seconds
        if isinstance(s, bool) or not (isinstance(s, int | float) and 0 <= s < math.inf):
            raise ValueError("NoImprovement.min_seconds must be a finite number >= 0")
        n = self.iterations
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
            raise ValueError("NoImprovement.iterations must be an integer >= 1")

    def should_stop(
        self,
        elapsed: float,
        stalled: float,
        budget: float,
        *,
        iterations: int = 0,
        stalled_iterations: int = 0,
    ) -> bool:
        """``stalled >= max(fraction * budget, min_seconds)``, or the count reached."""
        if self.iterations is not None and stalled_iterations >= self.iterations:
            return True
        if self.fraction is not None:
            return stalled >= max(self.fraction * budget, self.min_seconds)
        return False


@dataclass(frozen=True)
class UseBudget(_Combinable):
    """Never stop early: every search runs to its deadline (unless proved optimal)."""

    def should_stop(
        self,
        elapsed: float,
        stalled: float,
        budget: float,
        *,
        iterations: int = 0,
        stalled_iterations: int = 0,
    ) -> bool:
        """Always ``False``."""
        return False


@dataclass(frozen=True)
class MultipleCriteria(_Combinable):
    """Stop when any of ``criteria`` says so (what ``a | b`` builds)."""

    criteria: tuple[StoppingRule, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.criteria, tuple) or not self.criteria:
            raise ValueError("MultipleCriteria needs a non-empty tuple of criteria")
        for c in self.criteria:
            check_rule(c)

    def should_stop(
        self,
        elapsed: float,
        stalled: float,
        budget: float,
        *,
        iterations: int = 0,
        stalled_iterations: int = 0,
    ) -> bool:
        """Whether any criterion says stop."""
        return any(
            c.should_stop(
                elapsed,
                stalled,
                budget,
                iterations=iterations,
                stalled_iterations=stalled_iterations,
            )
            for c in self.criteria
        )


#: The planner's default: stop a search whose best has not improved for half its budget.
DEFAULT_STOPPING = NoImprovement(0.5)


@dataclass(frozen=True)
class Limits:
    """The hard limits a criterion sets, which a solver applies exactly (``None``: none)."""

    seconds: float | None = None
    iterations: int | None = None
    stall_iterations: int | None = None


def _parts(rule: StoppingRule) -> tuple[StoppingRule, ...]:
    if isinstance(rule, MultipleCriteria):
        return tuple(p for c in rule.criteria for p in _parts(c))
    return (rule,)


def _least(a: float | None, b: float | None) -> float | None:
    return b if a is None else a if b is None else min(a, b)


def limits(rule: StoppingRule | None) -> Limits:
    """The runtime cap, iteration cap and stall count that ``rule`` stops at, for a solver to
    plan its chunks of work by (any of them stops the search)."""
    seconds: float | None = None
    its: float | None = None
    stall: float | None = None
    for p in _parts(rule) if rule is not None else ():
        if isinstance(p, MaxRuntime):
            seconds = _least(seconds, float(p.seconds))
        elif isinstance(p, MaxIterations):
            its = _least(its, p.iterations)
        elif isinstance(p, NoImprovement) and p.iterations is not None:
            stall = _least(stall, p.iterations)
    return Limits(
        seconds,
        None if its is None else int(its),
        None if stall is None else int(stall),
    )


def is_deterministic(rule: StoppingRule | None) -> bool:
    """Whether ``rule`` decides by iteration counts alone (never by the clock), so that a
    search stopped by it is reproducible whatever the machine load. ``None`` is not."""
    if rule is None:
        return False
    for p in _parts(rule):
        if isinstance(p, MaxIterations):
            continue
        if isinstance(p, NoImprovement) and p.fraction is None:
            continue
        return False
    return True


def check_rule(rule: object) -> None:
    """Raise ``ValueError`` unless ``rule`` implements :class:`StoppingRule`."""
    if not isinstance(rule, StoppingRule):
        raise ValueError(
            "a stopping criterion needs a should_stop(elapsed, stalled, budget, *, iterations, "
            f"stalled_iterations) method, not {type(rule).__name__}"
        )
    try:
        params = inspect.signature(rule.should_stop).parameters
    except (TypeError, ValueError):
        return
    kinds = {p.kind for p in params.values()}
    if inspect.Parameter.VAR_KEYWORD in kinds:
        return
    missing = [k for k in ("iterations", "stalled_iterations") if k not in params]
    if missing:
        raise ValueError(
            f"{type(rule).__name__}.should_stop must also take the keyword arguments "
            f"{' and '.join(missing)} (iteration counts; see grammps.planner.stop.StoppingRule)"
        )
