"""The replaceable parts of a simulation, and the built-in ones a scenario picks by name.

Every part is a protocol, made per robot or per run by a factory:

=============  =====================================================  ==================
part           protocol (factory)                                     built in, by name
=============  =====================================================  ==================
path planner   :class:`~grammps.paths.planner.PathPlanner`            ``dstar``,
               (:data:`~grammps.paths.planner.PathPlannerFactory`)    ``dijkstra``
cost provider  :class:`~grammps.paths.provider.CostProvider`          (a
               (:data:`~grammps.paths.provider.CostProviderFactory`)  ``GridCostProvider``
                                                                      of the path planner)
navigator      :class:`~grammps.sim.navigator.LocalNavigator`         ``arc``
               (:data:`NavigatorFactory`)
vehicle        :class:`~grammps.sim.vehicle.Vehicle`                  by the robot's
               (:data:`VehicleFactory`)                               ``kind``: car, omni
transport      :class:`~grammps.intercom.transport.Transport`         ``in-process``,
               (:data:`TransportFactory`)                             ``serialized``
=============  =====================================================  ==================

A scenario names built-in parts in its ``parts`` field (``docs/scenarios.md``; the schema's
names, :class:`~grammps.sim.scenario.PartsSpec`, are exactly these tables' keys); only these
names are accepted, so a data file never chooses code to import. Python callers pass their own
factories to :class:`~grammps.sim.loop.Simulation`, which win over the scenario's names.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType

from grammps.intercom.transport import InProcessTransport, Transport
from grammps.paths.dijkstra import DijkstraReplanner
from grammps.paths.dstar import DStarLite
from grammps.paths.planner import PathPlannerFactory
from grammps.sim.navigator import ArcNavigator, LocalNavigator
from grammps.sim.scenario import PartsSpec, SimRobotSpec
from grammps.sim.vehicle import Vehicle, VehicleParams, make_vehicle

__all__ = [
    "NAVIGATORS",
    "PATH_PLANNERS",
    "TRANSPORTS",
    "NavigatorFactory",
    "TransportFactory",
    "VehicleFactory",
    "default_vehicle",
    "navigator_factory",
    "path_planner_factory",
    "transport_factory",
    "vehicle_params",
]

#: makes a robot's navigator: ``factory(robot_spec)``
NavigatorFactory = Callable[[SimRobotSpec], LocalNavigator]
#: makes a robot's vehicle at its start pose: ``factory(robot_spec)``
VehicleFactory = Callable[[SimRobotSpec], Vehicle]
#: makes the run's transport: ``factory()``
TransportFactory = Callable[[], Transport]


def _arc_navigator(spec: SimRobotSpec) -> LocalNavigator:
    return ArcNavigator()


def _serialized() -> Transport:
    return InProcessTransport(serialize=True)


#: the built-in path planners by the name a scenario gives them
PATH_PLANNERS: Mapping[str, PathPlannerFactory] = MappingProxyType(
    {"dstar": DStarLite, "dijkstra": DijkstraReplanner}
)
#: the built-in navigators by name
NAVIGATORS: Mapping[str, NavigatorFactory] = MappingProxyType({"arc": _arc_navigator})
#: the built-in transports by name (``serialized``: every message through JSON text)
TRANSPORTS: Mapping[str, TransportFactory] = MappingProxyType(
    {"in-process": InProcessTransport, "serialized": _serialized}
)


def vehicle_params(spec: SimRobotSpec) -> VehicleParams:
    """The body and limits of a scenario's robot."""
    w, length = spec.body
    return VehicleParams(
        spec.kind, w, length, spec.speed, spec.turn_radius, accel=1.0 if spec.kind == "car" else 1.5
    )


def default_vehicle(spec: SimRobotSpec) -> Vehicle:
    """The shipped vehicle of the robot's kind (:class:`~grammps.sim.vehicle.Car` or
    :class:`~grammps.sim.vehicle.Omni`) at its start pose."""
    x, y = spec.position
    return make_vehicle(vehicle_params(spec), x, y, math.radians(spec.heading))


def path_planner_factory(parts: PartsSpec) -> PathPlannerFactory:
    """The built-in path planner a scenario's ``parts`` names."""
    return PATH_PLANNERS[parts.path_planner]


def navigator_factory(parts: PartsSpec) -> NavigatorFactory:
    """The built-in navigator a scenario's ``parts`` names."""
    return NAVIGATORS[parts.navigator]


def transport_factory(parts: PartsSpec) -> TransportFactory:
    """The built-in transport a scenario's ``parts`` names."""
    return TRANSPORTS[parts.transport]
