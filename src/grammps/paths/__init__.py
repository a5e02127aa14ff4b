"""Dynamic path planning: grid maps, map processing, a path planner per goal, steering votes.

The replaceable parts are protocols: :class:`PathPlanner` (shipped: :class:`DStarLite`,
:class:`DijkstraReplanner`) made per goal by a :data:`PathPlannerFactory`, and
:class:`CostProvider` (shipped: :class:`GridCostProvider`) made by a
:data:`CostProviderFactory`.

See ``docs/paths.md`` for the conventions (cells, world coordinates, move costs) and the
measurements behind the design.
"""

from grammps.paths.dijkstra import DijkstraReplanner as DijkstraReplanner
from grammps.paths.dstar import DStarLite as DStarLite
from grammps.paths.dstar import PlannerStats as PlannerStats
from grammps.paths.grid import Cell as Cell
from grammps.paths.grid import Changes as Changes
from grammps.paths.grid import GridMap as GridMap
from grammps.paths.grid import Point as Point
from grammps.paths.grid import grid_edges as grid_edges
from grammps.paths.movingai import ScenProblem as ScenProblem
from grammps.paths.movingai import read_map as read_map
from grammps.paths.movingai import read_scen as read_scen
from grammps.paths.planner import PathPlanner as PathPlanner
from grammps.paths.planner import PathPlannerFactory as PathPlannerFactory
from grammps.paths.processing import ProcessingParams as ProcessingParams
from grammps.paths.processing import add_caution as add_caution
from grammps.paths.processing import diff as diff
from grammps.paths.processing import grow_obstacles as grow_obstacles
from grammps.paths.processing import process_perception as process_perception
from grammps.paths.processing import reduce_resolution as reduce_resolution
from grammps.paths.provider import CostProvider as CostProvider
from grammps.paths.provider import CostProviderFactory as CostProviderFactory
from grammps.paths.provider import GridCostProvider as GridCostProvider
from grammps.paths.startup import warmup as warmup
from grammps.paths.votes import arc_cells as arc_cells
from grammps.paths.votes import arc_votes as arc_votes
from grammps.paths.votes import curvature_fan as curvature_fan
from grammps.paths.votes import heading_votes as heading_votes
from grammps.paths.votes import votes as votes

__all__ = [
    "Cell",
    "Changes",
    "CostProvider",
    "CostProviderFactory",
    "DStarLite",
    "DijkstraReplanner",
    "GridCostProvider",
    "GridMap",
    "PathPlanner",
    "PathPlannerFactory",
    "PlannerStats",
    "Point",
    "ProcessingParams",
    "ScenProblem",
    "add_caution",
    "arc_cells",
    "arc_votes",
    "curvature_fan",
    "diff",
    "grid_edges",
    "grow_obstacles",
    "heading_votes",
    "process_perception",
    "read_map",
    "read_scen",
    "reduce_resolution",
    "votes",
    "warmup",
]
