"""The ``grammps`` command line: argument parsing, exit codes, output formats.

Each sub-command lives in its own module ``grammps.cli.<name>_cmd`` with two functions,
``add_arguments(parser)`` and ``run(args) -> int``. This module only dispatches and turns
errors into exit statuses (:data:`EXIT_STATUS`): :class:`grammps.errors.InputError` into a
message on stderr and status 2; an output that cannot be written into status 2 as well — a
full disk with a one-line message, a closed pipe (``grammps compile | head -1``) silently, as
the reader has gone — and Ctrl-C into status 130. Never a traceback for any of them.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from functools import partial
from typing import TYPE_CHECKING, TextIO

from grammps import __version__
from grammps.errors import InputError

if TYPE_CHECKING:
    from _typeshed import SupportsWrite

__all__ = ["COMMANDS", "EXIT_STATUS", "build_parser", "main"]

#: The exit statuses of every sub-command.
EXIT_STATUS: dict[int, str] = {
    0: "success",
    1: "the mission cannot be completed (an unreachable goal: the rest is still planned or run)",
    2: "bad input (a message on stderr), or an output that cannot be written (a full disk, "
    "a closed pipe); never a traceback",
    130: "interrupted (Ctrl-C)",
}

_EPILOG = "exit status: " + "; ".join(f"{code} {text}" for code, text in EXIT_STATUS.items())

#: errno values that mean "the output cannot be written" rather than a bug
_OUTPUT_ERRNOS = frozenset(
    {errno.EPIPE, errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS}
)

#: sub-command name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "compile": ("grammps.cli.compile_cmd", "print the plannable form of a mission"),
    "plan": ("grammps.cli.plan_cmd", "plan a mission on a scenario's costs"),
    "run": ("grammps.cli.run_cmd", "run a whole mission in simulation"),
    "node": ("grammps.cli.node_cmd", "run one robot of a mission across processes (Zenoh)"),
    "console": ("grammps.cli.console_cmd", "the operator's console for a distributed mission"),
    "certs": ("grammps.cli.certs_cmd", "make a fleet authority and issue certificates (TLS)"),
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

    def _print_message(self, message: str, file: SupportsWrite[str] | None = None) -> None:
        # argparse's own version drops write errors, so that `grammps --help > /dev/full`
        # would exit 0 having printed nothing; let them reach main() instead.
        if message:
            (file or sys.stderr).write(message)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``grammps`` command, with every sub-command."""
    parser = _Parser(
        prog="grammps",
        description="Plan and run missions for teams of mobile robots.",
        epilog=_EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"grammps {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=_EPILOG)
        importlib.import_module(module).add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``grammps`` command; return its exit status (see :data:`EXIT_STATUS`)."""
    try:
        return _main(argv)
    except OSError as exc:
        if exc.errno not in _OUTPUT_ERRNOS:
            raise
        return _output_failed(exc)


def _main(argv: Sequence[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit:  # --help, --version and usage errors: what they printed must get out
        sys.stdout.flush()
        raise
    module = importlib.import_module(COMMANDS[args.command][0])
    try:
        with warnings.catch_warnings():
            warnings.showwarning = partial(_show_warning, args.command)
            status: int = module.run(args)
        sys.stdout.flush()  # a write error surfaces here, not at interpreter exit
    except InputError as exc:
        print(f"grammps {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("grammps: interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:
        # rich turns a closed pipe into SystemExit(1) (Console.on_broken_pipe), which would
        # read as "mission not completed": report it as the closed pipe it is.
        if isinstance(exc.__context__, BrokenPipeError):
            return _output_failed(exc.__context__)
        raise
    return status


def _show_warning(
    command: str,
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """A warning as one line for people (``grammps plan: warning: ...``), not Python's form."""
    # stderr cannot be written: a warning is not worth failing the command for
    with contextlib.suppress(OSError):
        print(f"grammps {command}: warning: {message}", file=sys.stderr)


def _output_failed(exc: OSError) -> int:
    """Exit status 2 for an output that cannot be written, with no traceback later either.

    The standard output is pointed at the null device (the Python documentation's advice for
    a closed pipe), so that the interpreter's final flush of what is still buffered fails
    neither. A closed pipe gets no message (its reader has gone); anything else one line.
    """
    _silence_stdout()
    if exc.errno != errno.EPIPE:
        what = exc.filename if exc.filename is not None else "the output"
        reason = exc.strerror or os.strerror(exc.errno or 0)
        try:
            print(f"grammps: cannot write {what}: {reason}", file=sys.stderr)
            sys.stderr.flush()
        except OSError:
            pass  # stderr cannot be written either: the exit status is all that is left
    return 2


def _silence_stdout() -> None:
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # not a real file (e.g. captured in tests)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)
