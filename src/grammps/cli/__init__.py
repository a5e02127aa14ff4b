"""The ``grammps`` command line: argument parsing, exit codes, output formats.

Each sub-command lives in its own module ``grammps.cli.<name>_cmd`` with two functions,
``add_arguments(parser)`` and ``run(args) -> int``. This module only dispatches and turns
:class:`grammps.errors.InputError` into a message on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from grammps import __version__
from grammps.errors import InputError

__all__ = ["COMMANDS", "build_parser", "main"]

#: sub-command name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "compile": ("grammps.cli.compile_cmd", "print the plannable form of a mission"),
    "plan": ("grammps.cli.plan_cmd", "plan a mission on a scenario's costs"),
    "run": ("grammps.cli.run_cmd", "run a whole mission in simulation"),
    "path": (
        "grammps.cli.path_cmd",
        "shortest path cost on a grid map, or a whole Moving AI scenario",
    ),
}


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit with status 2 and a short message."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(2, f"grammps: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``grammps`` command, with every sub-command."""
    parser = _Parser(
        prog="grammps",
        description="Plan and run missions for teams of mobile robots.",
    )
    parser.add_argument("--version", action="version", version=f"grammps {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``grammps`` command; return its exit status."""
    args = build_parser().parse_args(argv)
    module = importlib.import_module(COMMANDS[args.command][0])
    try:
        status: int = module.run(args)
    except InputError as exc:
        print(f"grammps {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("grammps: interrupted", file=sys.stderr)
        return 130
    return status
