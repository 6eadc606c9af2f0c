"""The command line: ``ivs-drake run [SCENARIO] ...``, ``ivs-drake preview [SCENARIO] ...``,
``ivs-drake campaign [SCENARIO] ...``, ``ivs-drake plot RUN_DIR``, ``ivs-drake compare
RUN_DIR RUN_DIR...`` and ``ivs-drake scenarios``.

Exit codes of ``run``: 0 when the task converged, 3 when it ran and failed (any failure
status: the run's or the plan's); of ``campaign``: 0 when it ran, whatever the trials'
outcomes; of ``preview``: 0 when a run could start, 3 when it could not; of ``plot`` and
``compare``: 0 when the figures are written. 2 for bad usage
or bad input (one line on stderr, no traceback; ``ivs-drake`` alone prints the usage),
1 when the output could not be written once the work was done (a disk that filled up, an
unwritable stdout: one line saying so; ``--out`` is then as it was), 141 when stdout's
reader left (``| head``, silently), 130 / 143 / 129 when interrupted by SIGINT (Ctrl-C) /
SIGTERM / SIGHUP (``run --meshcat`` keeps the run's code when its viewer is closed with
Ctrl-C after the run). Messages show names and paths with their control characters escaped.

``run`` and ``preview`` replace ``--out`` whole once their results are all written, or leave
it as it was; every command holds ``--out``'s lock while it runs (:mod:`.results_folder`).
"""

from __future__ import annotations

import signal
import sys
import warnings

from ..interrupts import interrupt_in
from ..terminal import OutputError, PipeClosed, print_line, reason, say
from .campaign import campaign_command
from .common import folder_name
from .errors import EXIT_OK, EXIT_OUTPUT, EXIT_USAGE, UsageError, interrupted
from .parser import build_parser
from .plot import plot_command
from .preview import preview_command
from .run import run_command

__all__ = ["folder_name", "main"]


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ivs-drake`` and ``python -m ivs_drake``; returns the exit code."""
    # a name in a script the figures' font lacks is drawn with boxes: not worth 2 lines each
    warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from font",
                            category=UserWarning)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_usage(sys.stderr)
            print("ivs-drake: error: a command is required: run, preview, campaign, plot, "
                  "compare or scenarios (ivs-drake -h for help)", file=sys.stderr)
            return EXIT_USAGE
        if args.command == "scenarios":
            return list_scenarios()
        if args.command == "campaign":
            return campaign_command(args)
        if args.command == "preview":
            return preview_command(args)
        if args.command in ("plot", "compare"):
            return plot_command(args)
        return run_command(args)
    except UsageError as error:
        say(f"error: {error}")
        return EXIT_USAGE
    except OutputError as error:
        say(f"error: {error}")
        return EXIT_OUTPUT
    except PipeClosed:
        return 128 + signal.SIGPIPE
    except OSError as error:  # a file the command reads or writes (named in the message)
        say(f"error: {reason(error)}")
        return EXIT_OUTPUT
    except KeyboardInterrupt as interrupt:  # Interrupted too: SIGINT, SIGTERM or SIGHUP
        return interrupted(interrupt)
    except Exception as error:  # e.g. an ImportError: a signal during a module's start
        interrupt = interrupt_in(error)
        if interrupt is None:
            raise
        return interrupted(interrupt)


def list_scenarios() -> int:
    """``scenarios``: each built-in scenario's name and description."""
    import textwrap

    from ..scenario import builtin_scenarios, load_scenario

    for name in builtin_scenarios():
        description = " ".join(load_scenario(name).description.split())
        print_line(textwrap.fill(description, width=100, initial_indent=f"{name:<12} ",
                                 subsequent_indent=" " * 13, break_long_words=False,
                                 break_on_hyphens=False))
    return EXIT_OK
