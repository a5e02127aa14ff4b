"""The operator's console: a live web page and a JSON API over a running mission.

``grammps run SCENARIO --serve [HOST:]PORT`` runs the simulation at real time (times
``--time-scale``) and serves the page; see ``docs/console.md``. The server
(:class:`ConsoleServer`) reads a :class:`LiveSource`; :class:`InProcessSource` is the one over
an in-process :class:`~grammps.sim.loop.Simulation`.
"""

from grammps.console.server import ConsoleServer, parse_address, read_goals
from grammps.console.source import CommandError, InProcessSource, LiveSource

__all__ = [
    "CommandError",
    "ConsoleServer",
    "InProcessSource",
    "LiveSource",
    "parse_address",
    "read_goals",
]
