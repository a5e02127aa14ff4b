"""``grammps certs init DIR`` / ``grammps certs robot|operator|observer NAME... --dir DIR``: a
fleet's certificates (:mod:`grammps.security.certs`).

``init`` makes the fleet authority in DIR (``ca.key``, ``ca.pem``); ``robot``, ``operator`` and
``observer`` issue certificates whose common name is each NAME, signed by DIR's authority,
into ``DIR/robots/``, ``DIR/operators/``, ``DIR/observers/``. Keys are written with mode 0600
and never printed; an existing file is kept unless ``--force`` is given. Exit status: 0 done,
2 bad input (a bad name, no such DIR, no authority, a file that exists) with one line.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from grammps.security.certs import check_name, init_authority, issue

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The sub-commands of ``grammps certs``."""
    sub = parser.add_subparsers(dest="certs_command", metavar="ACTION", parser_class=type(parser))
    sub.required = True
    p = sub.add_parser("init", help="make a fleet authority (ca.key, ca.pem) in DIR")
    p.add_argument("dir", metavar="DIR", help="the fleet directory (created if missing)")
    p.add_argument("--fleet", default="grammps fleet", help="the authority's organisation name")
    p.add_argument("--force", action="store_true", help="replace an authority already in DIR")
    for role, what in (
        ("robot", "a robot (its node's identity)"),
        ("operator", "an operator (the console's identity)"),
        ("observer", "a listener that publishes nothing (a recorder)"),
    ):
        p = sub.add_parser(role, help=f"issue certificates for {what}, signed by DIR's authority")
        p.add_argument("names", nargs="+", metavar="NAME", help="the certificate's common name")
        p.add_argument("--dir", required=True, metavar="DIR", help="the fleet directory")
        p.add_argument("--force", action="store_true", help="re-issue existing certificates")


def run(args: argparse.Namespace) -> int:
    """Make the authority or issue the certificates; print what was written (paths only)."""
    if args.certs_command == "init":
        made = init_authority(args.dir, fleet=args.fleet, force=args.force)
        print(f"fleet authority: {made.certificate} (certificate), {made.key} (private key, 0600)")
        print(f"keep {made.key} off the robots; copy {made.certificate} to every member")
        return 0
    d = Path(args.dir)
    for name in args.names:  # every name checked before anything is written
        check_name(name, args.certs_command)
    for name in args.names:
        made = issue(d, name, args.certs_command, force=args.force)
        print(
            f"{made.role} {made.name}: {made.certificate} (certificate, CN={made.name}), "
            f"{made.key} (private key, 0600)"
        )
    return 0
