"""Cost providers: where the mission planner gets its travel costs.

The planner asks a :class:`CostProvider` for the costs it needs, no more: robot to goal from
each robot's *current* position, goal to goal, and robot speeds; ``inf`` means unreachable.
Providers here: :class:`EuclideanCosts` (straight lines, when there is no map) and
:class:`~grammps.mission.reference.TableCosts` (explicit tables). The path planners'
provider (``grammps.paths``) gives costs from D* Lite, one planner per goal.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from grammps.mission.metric import TravelCosts
from grammps.mission.reference import TableCosts

__all__ = ["CostProvider", "EuclideanCosts", "TableCosts"]

#: The protocol the planner needs (the same as the mission semantics': structural typing).
CostProvider = TravelCosts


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
