"""``grammps console --connect EP``: the operator's console for a distributed mission.

It joins the robots' network as an observer (:class:`grammps.console.remote.RemoteSource`) and
serves the same page and JSON API as ``grammps run --serve`` (``docs/console.md``); its
amendments and "fail this robot" go to the leader under the operator's name.

``--secure DIR --name NAME``: the session uses TLS with mutual authentication and the operator
certificate ``NAME`` of the fleet directory DIR (``ca.pem``, ``operators/NAME.pem`` and
``.key``), under the access control the nodes use. The page is served beyond loopback only over
HTTPS with a login token (:func:`add_page_arguments`, :func:`page_security`).
"""

from __future__ import annotations

import argparse
import contextlib
import ssl
import sys
import time
from collections.abc import Sequence
from typing import Any

from grammps.errors import InputError

__all__ = ["add_arguments", "add_page_arguments", "page_security", "run"]

#: wall seconds after which a console that has linked to no node says so
LINK_NOTE_AFTER = 10.0


def add_page_arguments(parser: argparse.ArgumentParser) -> None:
    """``--tls-cert FILE --tls-key FILE --token``: how the page is served (also for
    ``grammps run --serve``)."""
    parser.add_argument(
        "--tls-cert",
        metavar="FILE",
        default=None,
        help="serve the page over HTTPS with this PEM certificate (chain); needed to serve "
        "beyond 127.0.0.1, then with a login token",
    )
    parser.add_argument(
        "--tls-key", metavar="FILE", default=None, help="the private key of --tls-cert (PEM)"
    )
    parser.add_argument(
        "--token",
        action="store_true",
        help="require the login token on 127.0.0.1 too (always required beyond loopback); "
        "the address with the token is printed once at start",
    )


def page_security(
    args: argparse.Namespace,
    address: tuple[str, int],
    *,
    derived: tuple[str, str] | None = None,
    hint: str = "--tls-cert FILE --tls-key FILE",
) -> tuple[ssl.SSLContext | None, str | None]:
    """The page's TLS context and login token from ``--tls-cert``/``--tls-key``/``--token``
    (``derived``: the certificate and key to use beyond loopback when none is given)."""
    from grammps.console.server import is_loopback, serving_security

    cert, key = getattr(args, "tls_cert", None), getattr(args, "tls_key", None)
    if cert is None and key is None and derived is not None and not is_loopback(address[0]):
        cert, key = derived
    return serving_security(
        *address, certificate=cert, key=key, token=bool(getattr(args, "token", False)), hint=hint
    )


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
        "--secure",
        metavar="DIR",
        default=None,
        help="TLS links with mutual authentication, as the operator --name NAME of the fleet "
        "directory DIR (ca.pem, operators/NAME.pem and .key: `grammps certs operator NAME`); "
        "every --connect endpoint is then tls/HOST:PORT. Beyond loopback the page is served "
        "over HTTPS with that certificate unless --tls-cert is given",
    )
    add_page_arguments(parser)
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
    mission = args.mission or mission_id_for(scenario.name)
    secure = _secure(args, scenario.robot_names, mission)
    derived = None if not secure else (secure["tls"].certificate, secure["tls"].key)
    tls, token = page_security(
        args, address, derived=derived, hint="--tls-cert FILE --tls-key FILE (or --secure DIR)"
    )
    try:
        transport = ZenohParams(
            mission=mission, connect=tuple(args.connect), mode=args.mode, **secure
        )
    except ValueError as exc:
        raise InputError(str(exc)) from None
    source = RemoteSource(scenario, transport, operator=args.name)
    # InputError (exit 2) when it cannot listen
    server = ConsoleServer(source, *address, tls=tls, token=token)
    try:
        source.start()
    except TransportError as exc:
        server.stop()
        how = " (is the certificate the fleet's?)" if secure else ""
        raise InputError(f"the console's session cannot open{how}: {exc}") from None
    try:
        server.start()
        # the one place the token is shown: the address to open
        print(
            f"{scenario.name}: the console is at {server.login_url} (mission "
            f"{transport.mission}; Ctrl-C ends)",
            file=sys.stderr,
            flush=True,
        )
        ended: float | None = None
        started, noted = time.monotonic(), False
        with contextlib.suppress(KeyboardInterrupt):
            while True:
                time.sleep(0.2)
                if not noted and time.monotonic() - started >= LINK_NOTE_AFTER:
                    noted = True
                    if not source.rec.transport.peers():
                        print(_no_link_note(args, bool(secure)), file=sys.stderr, flush=True)
                if source.finished:
                    ended = ended if ended is not None else time.monotonic()
                    if time.monotonic() - ended >= args.linger:
                        break
    finally:
        server.stop()
        source.stop()
    return 0


def _secure(args: argparse.Namespace, robots: Sequence[str], mission: str) -> dict[str, Any]:
    """``ZenohParams``' ``tls``, ``access_control`` and ``auth`` for ``--secure DIR`` (none
    without);
    without it, ``tls/`` endpoints are refused at once (such a session could never link)."""
    if args.secure is None:
        tls_eps = [e for e in args.connect if e.startswith("tls/")]
        if tls_eps:
            raise InputError(
                f"--connect {tls_eps[0][:60]}: a tls/ endpoint is a secure fleet's; give "
                "--secure DIR with this operator's certificate (--name NAME: "
                "DIR/operators/NAME.pem and .key), without it the console cannot link"
            )
        return {}
    from grammps.security.acl import secure_transport

    if args.name in robots:
        raise InputError(
            f"--name {args.name!r} is a robot of the scenario; the console needs an operator's "
            "name and certificate"
        )
    return secure_transport(
        args.secure, args.name, "operator", mission, list(robots),
        forwarding=args.mode == "client",
    )  # fmt: skip


def _no_link_note(args: argparse.Namespace, secure: bool) -> str:
    eps = ", ".join(e[:60] for e in args.connect[:3])
    if secure:
        why = (
            "check the endpoints, and that the nodes run with --secure and the same fleet "
            "authority (a certificate of another authority, or one the nodes do not know as "
            "an operator, is refused)"
        )
    else:
        why = (
            "check the endpoints; a secure fleet (grammps node --secure) takes only tls/ "
            "endpoints and an operator certificate (--secure DIR --name NAME)"
        )
    return (
        f"grammps console: no node linked after {LINK_NOTE_AFTER:g} s at {eps}: {why}; "
        "the console keeps trying"
    )
