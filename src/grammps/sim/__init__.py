"""The simulator: a true world, robots that discover it, the base that plans for them.

A run in five lines (the shipped ``one-car`` scenario; :func:`shipped_scenarios` lists them
all, :meth:`SimScenario.load` reads your own file):

>>> from grammps.sim import SimScenario, Simulation, shipped_scenarios
>>> scenario = SimScenario.load(shipped_scenarios()["one-car"])
>>> result = Simulation(scenario, record_frames=False).run()
>>> result.summary.completed, len(result.summary.goals_reached)
(True, 5)

The parts a run is made of — the world (:class:`World`), each robot's vehicle
(:class:`Vehicle`) and local navigator (:class:`LocalNavigator`, :class:`ArcNavigator` the
built-in one), the base station (:class:`BaseStation`: shared map, path planners, mission
planner) and the transport between them (:mod:`grammps.intercom`) — are public, so a caller
can replace one and keep the rest. Figures of a result are in :mod:`grammps.viz`.
"""

from grammps.sim.base import BaseStation as BaseStation
from grammps.sim.loop import NullObserver as NullObserver
from grammps.sim.loop import SimObserver as SimObserver
from grammps.sim.loop import SimStatus as SimStatus
from grammps.sim.loop import Simulation as Simulation
from grammps.sim.loop import start_costs as start_costs
from grammps.sim.navigator import ArcNavigator as ArcNavigator
from grammps.sim.navigator import ArcNavigatorParams as ArcNavigatorParams
from grammps.sim.navigator import LocalNavigator as LocalNavigator
from grammps.sim.navigator import NavigatorView as NavigatorView
from grammps.sim.result import Frame as Frame
from grammps.sim.result import GoalVisit as GoalVisit
from grammps.sim.result import RobotRecord as RobotRecord
from grammps.sim.result import RunResult as RunResult
from grammps.sim.result import RunSummary as RunSummary
from grammps.sim.result import WorldRecord as WorldRecord
from grammps.sim.robot import Robot as Robot
from grammps.sim.robot import RobotState as RobotState
from grammps.sim.scenario import SimParams as SimParams
from grammps.sim.scenario import SimRobotSpec as SimRobotSpec
from grammps.sim.scenario import SimScenario as SimScenario
from grammps.sim.scenario import resolve_scenario as resolve_scenario
from grammps.sim.scenario import shipped_scenarios as shipped_scenarios
from grammps.sim.vehicle import Arc as Arc
from grammps.sim.vehicle import Command as Command
from grammps.sim.vehicle import Vehicle as Vehicle
from grammps.sim.vehicle import VehicleParams as VehicleParams
from grammps.sim.world import World as World

__all__ = [
    "Arc",
    "ArcNavigator",
    "ArcNavigatorParams",
    "BaseStation",
    "Command",
    "Frame",
    "GoalVisit",
    "LocalNavigator",
    "NavigatorView",
    "NullObserver",
    "Robot",
    "RobotRecord",
    "RobotState",
    "RunResult",
    "RunSummary",
    "SimObserver",
    "SimParams",
    "SimRobotSpec",
    "SimScenario",
    "SimStatus",
    "Simulation",
    "Vehicle",
    "VehicleParams",
    "World",
    "WorldRecord",
    "resolve_scenario",
    "shipped_scenarios",
    "start_costs",
]
