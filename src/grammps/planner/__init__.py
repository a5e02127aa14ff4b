"""The central mission planner: costs, metrics, the search, component solvers, replanning."""

from grammps.planner.calibrate import Calibration as Calibration
from grammps.planner.costs import CostProvider as CostProvider
from grammps.planner.costs import EuclideanCosts as EuclideanCosts
from grammps.planner.costs import TableCosts as TableCosts
from grammps.planner.flat import CostRangeError as CostRangeError
from grammps.planner.planner import MissionPlanner as MissionPlanner
from grammps.planner.planner import PlannerParams as PlannerParams
from grammps.planner.result import Event as Event
from grammps.planner.result import EventKind as EventKind
from grammps.planner.result import Plan as Plan
from grammps.planner.result import Unreachable as Unreachable

__all__ = [
    "Calibration",
    "CostProvider",
    "CostRangeError",
    "EuclideanCosts",
    "Event",
    "EventKind",
    "MissionPlanner",
    "Plan",
    "PlannerParams",
    "TableCosts",
    "Unreachable",
]
