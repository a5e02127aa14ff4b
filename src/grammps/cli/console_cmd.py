"""``grammps console --connect EP``: the operator's console for a distributed mission.

It joins the robots' network as an observer (:class:`grammps.console.remote.RemoteSource`) and
serves the same page and JSON API as ``grammps run --serve`` (``docs/console.md``); its
amendments and "fail this robot" go to the leader under the operator's name.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

from grammps.errors import InputError

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``grammps console``."""
    parser.add_argument(
        "--connect",
        action="append",
        required=True,
        metavar="EP",
        help="a node's endpoint, e.g. tcp/192.168.1.20:7447 (repeat for more)",
    )
    parser.add_argument(
        "--scenario",
        metavar="SCENARIO",
        default=None,
        help="the scenario the nodes run (a file or shipped name; default: the built-in one)",
    )
    parser.add_argument("--mission", metavar="ID", help="mission id (default: the scenario's)")
    parser.add_argument(
        "--serve",
        metavar="[HOST:]PORT",
        default="8000",
        help="where the page is served (default 127.0.0.1:8000; 0: a free port)",
    )
    parser.add_argument(
        "--name", default="operator", metavar="NAME", help="the operator's name (default operator)"
    )
    parser.add_argument(
        "--mode",
        choices=("peer", "client"),
        default="peer",
        help="Zenoh mode: peer (default) or client (of routers: a ring team)",
    )
    parser.add_argument(
        "--linger",
        type=float,
        default=5.0,
        metavar="S",
        help="seconds the page stays up after the mission ended (default 5)",
    )


def run(args: argparse.Namespace) -> int:
    """Serve the console until the mission ends (and ``--linger`` more seconds) or Ctrl-C."""
    from grammps.cli.node_cmd import load_scenario, mission_id_for
    from grammps.cli.run_cmd import DEFAULT_SCENARIO
    from grammps.console.remote import RemoteSource
    from grammps.console.server import ConsoleServer, parse_address
    from grammps.intercom.zenoh_transport import TransportError, ZenohParams

    address = parse_address(args.serve)
    if not (0 <= args.linger <= 3600):
        raise InputError(f"--linger must be seconds in [0, 3600], got {args.linger!r}")
    scenario = load_scenario(args.scenario or DEFAULT_SCENARIO)
    try:
        transport = ZenohParams(
            mission=args.mission or mission_id_for(scenario.name),
            connect=tuple(args.connect),
            mode=args.mode,
        )
    except ValueError as exc:
        raise InputError(str(exc)) from None
    source = RemoteSource(scenario, transport, operator=args.name)
    server = ConsoleServer(source, *address)  # InputError (exit 2) when it cannot listen
    try:
        source.start()
    except TransportError as exc:
        raise InputError(str(exc)) from None
    try:
        server.start()
        print(
            f"{scenario.name}: the console is at {server.url} (mission {transport.mission}; "
            "Ctrl-C ends)",
            file=sys.stderr,
            flush=True,
        )
        ended: float | None = None
        with contextlib.suppress(KeyboardInterrupt):
            while True:
                time.sleep(0.2)
                if source.finished:
                    ended = ended if ended is not None else time.monotonic()
                    if time.monotonic() - ended >= args.linger:
                        break
    finally:
        server.stop()
        source.stop()
    return 0
