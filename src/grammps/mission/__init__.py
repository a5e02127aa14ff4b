"""The mission language: syntax tree, parser, printer, reference semantics, grammar compiler."""

from grammps.mission.ast import And as And
from grammps.mission.ast import Goal as Goal
from grammps.mission.ast import Mission as Mission
from grammps.mission.ast import Or as Or
from grammps.mission.ast import Robot as Robot
from grammps.mission.ast import Task as Task
from grammps.mission.ast import Then as Then
from grammps.mission.compile import compile_mission as compile_mission
from grammps.mission.compile import is_plannable as is_plannable
from grammps.mission.errors import MissionNameError as MissionNameError
from grammps.mission.errors import MissionSyntaxError as MissionSyntaxError
from grammps.mission.metric import Metric as Metric
from grammps.mission.metric import TravelCosts as TravelCosts
from grammps.mission.parser import parse_mission as parse_mission
from grammps.mission.parser import read_mission_arg as read_mission_arg
from grammps.mission.plannable import Component as Component
from grammps.mission.plannable import Kind as Kind
from grammps.mission.plannable import Plannable as Plannable
from grammps.mission.printer import format_mission as format_mission
from grammps.mission.reduce import reduce_mission as reduce_mission

__all__ = [
    "And",
    "Component",
    "Goal",
    "Kind",
    "Metric",
    "Mission",
    "MissionNameError",
    "MissionSyntaxError",
    "Or",
    "Plannable",
    "Robot",
    "Task",
    "Then",
    "TravelCosts",
    "compile_mission",
    "format_mission",
    "is_plannable",
    "parse_mission",
    "read_mission_arg",
    "reduce_mission",
]
