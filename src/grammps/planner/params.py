"""The mission planner's parameters (:class:`PlannerParams`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from grammps.planner.calibrate import CalibrationSpec, check_spec
from grammps.planner.stop import DEFAULT_STOPPING, StoppingRule, check_rule
from grammps.planner.whole import WholeParams

__all__ = ["PlannerParams"]


@dataclass(frozen=True)
class PlannerParams:
    """Parameters of the mission planner.

    Parameters
    ----------
    time_limit
        Seconds for one whole plan (the search stops and returns its best plan).
    seed
        Seed of the annealing (plans are reproducible for a given seed).
    exact_slots
        Parts with more slots than this are not searched exhaustively as a whole (their
        components still are, where their solvers can).
    replan_share
        Share of ``time_limit`` a warm-started replan of an annealed component may use.
    calibration
        What decides between exact and heuristic search for TSP and MTSP components: a
        :class:`~grammps.planner.calibrate.Calibration`, ``"default"`` (the built-in table),
        ``"machine"`` (this machine's cached measurement) or a calibration file's path.
        ``None``: ``$GRAMMPS_CALIBRATION``, else the built-in table
        (:func:`~grammps.planner.calibrate.get_calibration`).
    stopping
        When a heuristic search stops before its time is up
        (:class:`~grammps.planner.stop.StoppingRule`; default: when its best has not improved
        for half its budget). ``None``: the component solvers' own iteration patience (the
        behaviour before the whole-mission search).
    mission_search
        ``"whole"``: components are conditioned on what precedes and follows them, and a
        coupled part (a ``->``, an ``&`` with edges or under a weighted metric) is improved as
        one flat execution afterwards; ``"parts"``: part by part, each from the state the
        previous one leaves (the behaviour before).
    improve_share
        Share of a coupled part's time kept for the whole-mission search after its first
        plan (``mission_search="whole"``).
    whole
        Parameters of the whole-mission search (:class:`~grammps.planner.whole.WholeParams`).
    """

    time_limit: float = 2.0
    seed: int = 0
    exact_slots: int = 12
    replan_share: float = 0.1
    calibration: CalibrationSpec = None
    stopping: StoppingRule | None = DEFAULT_STOPPING
    mission_search: str = "whole"
    improve_share: float = 0.3
    whole: WholeParams = field(default_factory=WholeParams)

    def __post_init__(self) -> None:
        if not (self.time_limit > 0 and math.isfinite(self.time_limit)):
            raise ValueError("time_limit must be a positive number of seconds")
        if self.exact_slots < 0:
            raise ValueError("exact_slots must be >= 0")
        if not 0 < self.replan_share <= 1:
            raise ValueError("replan_share must be in (0, 1]")
        check_spec(self.calibration)
        if self.stopping is not None:
            check_rule(self.stopping)
        if self.mission_search not in ("whole", "parts"):
            raise ValueError(
                f"mission_search must be 'whole' or 'parts', not {self.mission_search!r}"
            )
        if not 0 <= self.improve_share < 1:
            raise ValueError("improve_share must be in [0, 1)")
        if not isinstance(self.whole, WholeParams):
            raise ValueError("whole must be a WholeParams")
