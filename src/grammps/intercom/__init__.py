"""The Intercom: messages, transports, map exchange, position sharing, stop-and-wait."""

from grammps.intercom.mapping import MapPublisher as MapPublisher
from grammps.intercom.mapping import SharedMap as SharedMap
from grammps.intercom.mapping import cells_in_polygon as cells_in_polygon
from grammps.intercom.mapping import obstacle_map as obstacle_map
from grammps.intercom.mapping import process_raw as process_raw
from grammps.intercom.messages import ArcSet as ArcSet
from grammps.intercom.messages import Assignment as Assignment
from grammps.intercom.messages import ClearFootprint as ClearFootprint
from grammps.intercom.messages import GoalArrival as GoalArrival
from grammps.intercom.messages import MapUpdate as MapUpdate
from grammps.intercom.messages import Message as Message
from grammps.intercom.messages import Pose as Pose
from grammps.intercom.messages import RobotStatus as RobotStatus
from grammps.intercom.messages import Votes as Votes
from grammps.intercom.messages import message_from_dict as message_from_dict
from grammps.intercom.stop_wait import StopAndWait as StopAndWait
from grammps.intercom.stop_wait import StopDecision as StopDecision
from grammps.intercom.stop_wait import StopState as StopState
from grammps.intercom.transport import InProcessTransport as InProcessTransport
from grammps.intercom.transport import Transport as Transport

__all__ = [
    "ArcSet",
    "Assignment",
    "ClearFootprint",
    "GoalArrival",
    "InProcessTransport",
    "MapPublisher",
    "MapUpdate",
    "Message",
    "Pose",
    "RobotStatus",
    "SharedMap",
    "StopAndWait",
    "StopDecision",
    "StopState",
    "Transport",
    "Votes",
    "cells_in_polygon",
    "message_from_dict",
    "obstacle_map",
    "process_raw",
]
