"""Running across robots: one process per robot over Eclipse Zenoh (``grammps node``).

:class:`~grammps.node.runtime.Node` is one robot's process; :class:`~grammps.node.mission.Leader`
the mission planner and path planners of the leader; :mod:`grammps.node.launch` starts a whole
team on loopback and gathers the run's result from what went over the network
(``grammps run --distributed``).
"""

from grammps.node.mission import Leader as Leader
from grammps.node.mission import MissionContext as MissionContext
from grammps.node.mission import leader_of as leader_of
from grammps.node.mission import newer as newer
from grammps.node.runtime import Node as Node
from grammps.node.runtime import NodeParams as NodeParams

__all__ = ["Leader", "MissionContext", "Node", "NodeParams", "leader_of", "newer"]
