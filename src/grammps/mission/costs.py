"""Travel-cost providers without a map: explicit tables and straight lines.

Both implement :class:`grammps.mission.metric.TravelCosts` (costs are path lengths, ``inf``
when unreachable; a leg takes ``cost / speed(robot)``). The path planners' provider
(``grammps.paths``) gives costs from D* Lite over a grid.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from grammps.mission.metric import INF

__all__ = ["EuclideanCosts", "TableCosts"]


@dataclass
class TableCosts:
    """Travel costs from explicit tables (missing entries are unreachable).

    >>> c = TableCosts({"R1": {"G1": 3.0}}, {"G1": {"G2": 4.0}}, symmetric=True)
    >>> c.goal_to_goal("G2", "G1"), c.goal_to_goal("G1", "G1"), c.robot_to_goal("R1", "G2")
    (4.0, 0.0, inf)
    """

    robot_costs: Mapping[str, Mapping[str, float]]
    goal_costs: Mapping[str, Mapping[str, float]]
    speeds: Mapping[str, float] = field(default_factory=dict)
    symmetric: bool = False

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """Cost from the robot's start to the goal."""
        return float(self.robot_costs.get(robot, {}).get(goal, INF))

    def goal_to_goal(self, a: str, b: str) -> float:
        """Cost from goal ``a`` to goal ``b``."""
        if a == b:
            return 0.0
        v = self.goal_costs.get(a, {}).get(b)
        if v is None and self.symmetric:
            v = self.goal_costs.get(b, {}).get(a)
        return INF if v is None else float(v)

    def speed(self, robot: str) -> float:
        """The robot's speed (default 1)."""
        return float(self.speeds.get(robot, 1.0))


@dataclass
class EuclideanCosts:
    """Straight-line distances between positions.

    >>> c = EuclideanCosts({"R1": (0.0, 0.0)}, {"G1": (3.0, 4.0)}, {"R1": 2.0})
    >>> c.robot_to_goal("R1", "G1"), c.speed("R1")
    (5.0, 2.0)
    """

    robots: dict[str, tuple[float, float]]
    goals: Mapping[str, tuple[float, float]]
    speeds: Mapping[str, float] = field(default_factory=dict)

    def robot_to_goal(self, robot: str, goal: str) -> float:
        """Distance from the robot's position to the goal."""
        return math.dist(self.robots[robot], self.goals[goal])

    def goal_to_goal(self, a: str, b: str) -> float:
        """Distance between two goals."""
        return math.dist(self.goals[a], self.goals[b])

    def speed(self, robot: str) -> float:
        """The robot's speed (default 1)."""
        return float(self.speeds.get(robot, 1.0))

    def set_robot_position(self, robot: str, position: tuple[float, float]) -> None:
        """Move a robot (its costs follow)."""
        self.robots[robot] = (float(position[0]), float(position[1]))
