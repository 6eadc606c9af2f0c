"""The command's lines: results on stdout (:func:`print_line`), one-line messages on stderr
(:func:`say`) with the control characters of a name or a path escaped, and what a write
to them that fails (a full disk, a closed pipe) becomes."""

from __future__ import annotations

import os
import sys

from .scenario.typed_yaml import printable


class OutputError(Exception):
    """The command's output could not be written after its work was done (exit 1)."""


class PipeClosed(Exception):
    """stdout's reader has gone (exit 128 + SIGPIPE, silently, as a shell tool does)."""


def print_line(line: str) -> None:
    """A line of the command's results on stdout; OutputError when stdout cannot be
    written (a full disk), PipeClosed when its reader left (e.g. ``| head``)."""
    try:
        print(line, flush=True)
    except BrokenPipeError:  # the reader left: nothing to say
        _silence_stdout()
        raise PipeClosed from None
    except OSError as error:
        _silence_stdout()
        raise OutputError(f"cannot write to stdout ({reason(error)})") from None


def say(message: str) -> None:
    """One line "ivs-drake: MESSAGE" on stderr, its control characters (a path's, a
    name's, a line break) escaped; nothing when stderr cannot be written."""
    try:
        print(f"ivs-drake: {printable(message)}", file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def reason(error: OSError) -> str:
    """'No space left on device: /path' of an OSError."""
    text = error.strerror or type(error).__name__
    return f"{text}: {error.filename}" if error.filename else text


def _silence_stdout() -> None:
    """Send what is left of stdout to /dev/null: the interpreter's last flush at exit
    would fail again (and print a traceback of its own)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass
