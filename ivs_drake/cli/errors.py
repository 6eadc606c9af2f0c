"""The command line's exit codes and its errors: bad usage or input (:class:`UsageError`,
exit code 2 with one line), an interrupt (:func:`interrupted`)."""

from __future__ import annotations

import argparse
import signal

from ..terminal import say

EXIT_OK, EXIT_OUTPUT, EXIT_USAGE, EXIT_FAILED = 0, 1, 2, 3


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit code 2."""

    def error(self, message):
        """Bad usage: a UsageError (one line, exit code 2), not argparse's exit."""
        raise UsageError(message)


class UsageError(Exception):
    """Bad usage or bad input: :func:`ivs_drake.cli.main` says its message in one line and
    exits with code 2."""


def interrupted(interrupt: KeyboardInterrupt) -> int:
    """The exit code of an interrupted command, said in one line (unless said already)."""
    if not getattr(interrupt, "reported", False):
        name = getattr(interrupt, "name", None)
        say("interrupted" + (f" by {name}" if name else ""))
    return 128 + getattr(interrupt, "signum", signal.SIGINT)
