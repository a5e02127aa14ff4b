"""The error types that mean *bad input* (exit status 2 on the command line)."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(Exception):
    """Bad input from the user: a malformed mission, unknown name, broken file.

    The message is meant for people: one paragraph, with file, line and column where they
    apply. The command line prints it and exits with status 2, never with a traceback.
    """
