"""The simulator: a true world, robots that discover it, the base that plans for them.

A run in five lines (the shipped ``one-car`` scenario; :func:`shipped_scenarios` lists them
all, :meth:`SimScenario.load` reads your own file):

>>> from grammps.sim import SimScenario, Simulation, shipped_scenarios
>>> scenario = SimScenario.load(shipped_scenarios()["one-car"])
>>> result = Simulation(scenario, record_frames=False).run()
>>> result.summary.completed, len(result.summary.goals_reached)
(True, 5)

The parts a run is made of — the world (:class:`World`), each robot's vehicle (the
:class:`Vehicle` protocol; :class:`Car` and :class:`Omni` built in) and local navigator
(:class:`LocalNavigator`; :class:`ArcNavigator` built in), the base station
(:class:`BaseStation`: shared map, path planners, mission planner) and the transport between
them (:mod:`grammps.intercom`) — are public, so a caller can replace one and keep the rest
(``Simulation(..., navigator_factory=...)``, or a scenario's ``parts`` field for the built-in
ones; docs/simulation.md, "Replacing a part"). Figures of a result are in :mod:`grammps.viz`.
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
from grammps.sim.parts import NAVIGATORS as NAVIGATORS
from grammps.sim.parts import PATH_PLANNERS as PATH_PLANNERS
from grammps.sim.parts import TRANSPORTS as TRANSPORTS
from grammps.sim.parts import NavigatorFactory as NavigatorFactory
from grammps.sim.parts import TransportFactory as TransportFactory
from grammps.sim.parts import VehicleFactory as VehicleFactory
from grammps.sim.parts import default_vehicle as default_vehicle
from grammps.sim.parts import vehicle_params as vehicle_params
from grammps.sim.result import Frame as Frame
from grammps.sim.result import GoalVisit as GoalVisit
from grammps.sim.result import RobotRecord as RobotRecord
from grammps.sim.result import RunResult as RunResult
from grammps.sim.result import RunSummary as RunSummary
from grammps.sim.result import WorldRecord as WorldRecord
from grammps.sim.robot import Robot as Robot
from grammps.sim.robot import RobotState as RobotState
from grammps.sim.scenario import PartsSpec as PartsSpec
from grammps.sim.scenario import SimParams as SimParams
from grammps.sim.scenario import SimRobotSpec as SimRobotSpec
from grammps.sim.scenario import SimScenario as SimScenario
from grammps.sim.scenario import resolve_scenario as resolve_scenario
from grammps.sim.scenario import shipped_scenarios as shipped_scenarios
from grammps.sim.vehicle import STOP as STOP
from grammps.sim.vehicle import Arc as Arc
from grammps.sim.vehicle import Car as Car
from grammps.sim.vehicle import Command as Command
from grammps.sim.vehicle import Omni as Omni
from grammps.sim.vehicle import Vehicle as Vehicle
from grammps.sim.vehicle import VehicleParams as VehicleParams
from grammps.sim.vehicle import make_vehicle as make_vehicle
from grammps.sim.world import World as World

__all__ = [
    "NAVIGATORS",
    "PATH_PLANNERS",
    "STOP",
    "TRANSPORTS",
    "Arc",
    "ArcNavigator",
    "ArcNavigatorParams",
    "BaseStation",
    "Car",
    "Command",
    "Frame",
    "GoalVisit",
    "LocalNavigator",
    "NavigatorFactory",
    "NavigatorView",
    "NullObserver",
    "Omni",
    "PartsSpec",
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
    "TransportFactory",
    "Vehicle",
    "VehicleFactory",
    "VehicleParams",
    "World",
    "WorldRecord",
    "default_vehicle",
    "make_vehicle",
    "resolve_scenario",
    "shipped_scenarios",
    "start_costs",
    "vehicle_params",
]
