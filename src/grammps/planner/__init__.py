"""The central mission planner: costs, metrics, the search, component solvers, replanning."""

import warnings

from grammps.planner.calibrate import Calibration as Calibration
from grammps.planner.costs import EuclideanCosts as EuclideanCosts
from grammps.planner.costs import TableCosts as TableCosts
from grammps.planner.costs import TravelCosts as TravelCosts
from grammps.planner.flat import CostRangeError as CostRangeError
from grammps.planner.planner import MissionPlanner as MissionPlanner
from grammps.planner.planner import PlannerParams as PlannerParams
from grammps.planner.result import Event as Event
from grammps.planner.result import EventKind as EventKind
from grammps.planner.result import Plan as Plan
from grammps.planner.result import Unreachable as Unreachable
from grammps.planner.stop import MaxIterations as MaxIterations
from grammps.planner.stop import MaxRuntime as MaxRuntime
from grammps.planner.stop import MultipleCriteria as MultipleCriteria
from grammps.planner.stop import NoImprovement as NoImprovement
from grammps.planner.stop import StoppingRule as StoppingRule
from grammps.planner.stop import UseBudget as UseBudget

__all__ = [
    "Calibration",
    "CostRangeError",
    "EuclideanCosts",
    "Event",
    "EventKind",
    "MaxIterations",
    "MaxRuntime",
    "MissionPlanner",
    "MultipleCriteria",
    "NoImprovement",
    "Plan",
    "PlannerParams",
    "StoppingRule",
    "TableCosts",
    "TravelCosts",
    "Unreachable",
    "UseBudget",
]


def __getattr__(name: str) -> object:
    """``CostProvider``: the old name of :class:`TravelCosts`, deprecated (one release)."""
    if name == "CostProvider":
        warnings.warn(
            "grammps.planner.CostProvider is deprecated: use grammps.planner.TravelCosts "
            "(the same protocol as grammps.mission.metric.TravelCosts)",
            DeprecationWarning,
            stacklevel=2,
        )
        return TravelCosts
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
