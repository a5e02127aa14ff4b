"""Cost providers: where the mission planner gets its travel costs.

The planner asks a :class:`~grammps.mission.metric.TravelCosts` (the protocol of the mission
semantics, one name for both layers) for the costs it needs, no more: robot to goal from each
robot's *current* position, goal to goal, and robot speeds; ``inf`` means unreachable.
Providers: :class:`~grammps.mission.costs.EuclideanCosts` (straight lines, when there is no
map) and :class:`~grammps.mission.costs.TableCosts` (explicit tables), both re-exported here;
the path planners' provider (``grammps.paths``) gives costs from D* Lite, one planner per goal.
"""

from __future__ import annotations

import warnings

from grammps.mission.costs import EuclideanCosts, TableCosts
from grammps.mission.metric import TravelCosts

__all__ = ["EuclideanCosts", "TableCosts", "TravelCosts"]


def __getattr__(name: str) -> object:
    """``CostProvider``: the old name of :class:`TravelCosts`, deprecated (one release)."""
    if name == "CostProvider":
        warnings.warn(
            "grammps.planner.costs.CostProvider is deprecated: use "
            "grammps.mission.metric.TravelCosts (also grammps.planner.TravelCosts)",
            DeprecationWarning,
            stacklevel=2,
        )
        return TravelCosts
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
