"""What the commands share: the scenario they load (with the robot section Drake needs, the
command's options written into its fields, its base placed), the results folder they lock
and replace whole, the checks of a rendered run, the figure options and the plugins."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from ..interrupts import Interrupted, interrupt_in, signals_interrupt
from ..progress import StatusLine
from ..terminal import OutputError, reason, say
from .errors import UsageError

MAX_DPI = 1200  # run --dpi
#: Room --out's disk must have (bytes): a run writes 5-15 MB (replay.html grows with the
#: frames), its video up to about 100 MB more, a preview about 0.2 MB.
RUN_BYTES, VIDEO_BYTES, PREVIEW_BYTES = 20_000_000, 100_000_000, 1_000_000


def drake_scenario(name: str):
    """The scenario SCENARIO names (built-in or a YAML file), with the robot section the
    Drake diagram needs; UsageError naming the file and the field otherwise."""
    from ..scenario import load_scenario, shadows_builtin

    if shadows_builtin(name):
        say(f"{name}: read the file {os.path.join('.', name)}, not the built-in scenario "
            f"{name} (a file of that name is here)")
    try:
        scenario = load_scenario(name)
    except ValueError as error:  # names the file and the field
        raise UsageError(str(error)) from None
    if scenario.robot is None:
        raise UsageError(f"{name}: robot: missing (the Drake diagram needs the arm's "
                         "placement)")
    return scenario


def with_options(scenario, options: dict):
    """The scenario with the command's options written into their fields
    (:func:`ivs_drake.scenario.run_config.apply_run_options`); UsageError naming the
    option for an unknown value."""
    from ..scenario.run_config import apply_run_options

    try:
        return apply_run_options(scenario, prefix="--", **options)
    except ValueError as error:
        raise UsageError(str(error)) from None


def check_rendered(scenario, renderer: str | None) -> None:
    """UsageError when --renderer is given without a rendered run (scenario.run.mode), or
    when a rendered run could not use its renderer (truth.renderer; no X display for gl)
    or its camera (a skew)."""
    if renderer is not None and scenario.run.mode != "rendered":
        raise UsageError("--renderer needs --mode rendered (an ideal run renders no image)")
    if scenario.run.mode == "rendered":
        from ..drake.camera import check_renderer

        if scenario.camera.skew_px != 0:
            raise UsageError(f"{scenario.name}: camera.skew_px: must be 0 for a rendered run "
                             f"(Drake's cameras have no skew; --mode ideal takes it), got "
                             f"{scenario.camera.skew_px:g}")
        try:
            check_renderer(scenario.truth.renderer)
        except ValueError as error:
            raise UsageError(str(error)) from None


def placed(scenario):
    """(BasePlacement, the scenario with robot.X_WBase set): the base placement search
    (:mod:`ivs_drake.drake.base_placement`) when the scenario gives no base; UsageError
    when the search has no cell to try."""
    from ..drake.base_placement import place_scenario_base, with_placed_base

    try:
        with StatusLine().ticking("placing the arm's base"):
            placement = place_scenario_base(scenario)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if placement.placed:
        print(f"{scenario.name}: robot.X_WBase not given: the base placed at "
              f"{placement.where()} ({placement.cells} cells, {placement.time_s:.1f} s; best "
              f"cell {placement.status})", file=sys.stderr)
    return placement, with_placed_base(scenario)


def hold_lock(stack: contextlib.ExitStack, out: Path) -> None:
    """Hold the lock of the results folder ``out`` until ``stack`` closes
    (:func:`.results_folder.lock_folder`); UsageError naming the holder when another
    process holds it."""
    from ..results_folder import lock_folder

    try:
        stack.enter_context(lock_folder(Path(os.path.realpath(out))))
    except ValueError as error:
        raise UsageError(f"--out {error}") from None


@contextlib.contextmanager
def staged_results(out: Path, marker: str, *, overwrite: bool, need_bytes: int, what: str):
    """Lock ``out`` and yield its partial folder (:class:`.results_folder.StagedFolder`,
    whose ``commit()`` replaces ``out`` whole) with SIGINT and SIGTERM raising Interrupted;
    UsageError when ``out`` is locked or refused. An exception or a signal before the
    commit removes the partial folder and says on stderr that ``out`` is as it was."""
    from ..results_folder import StagedFolder

    with contextlib.ExitStack() as stack:
        hold_lock(stack, out)
        try:
            staged = StagedFolder(out, marker, overwrite=overwrite, need_bytes=need_bytes,
                                  what=what)
        except ValueError as error:
            raise UsageError(f"--out {error}") from None
        except OSError as error:
            raise UsageError(f"--out {out}: cannot write there ({error.strerror})") from None
        if staged.restored:
            say(f"{out}: put back the earlier results (their replace was cut short by a "
                "kill)")
        try:
            with signals_interrupt():
                yield staged
        except OSError as error:  # e.g. the disk filled up while writing the results
            if staged.committed:
                raise
            staged.discard()
            raise OutputError(f"the results could not be written ({reason(error)}); its "
                              f"partial output was removed and {out} is as it was") from None
        except BaseException as error:
            if staged.committed:
                raise
            staged.discard()
            interrupt = interrupt_in(error)  # a signal, maybe inside a module's start
            why = (f"interrupted by {interrupt.name}" if isinstance(interrupt, Interrupted)
                   else "interrupted" if interrupt is not None
                   else f"stopped by {type(error).__name__}")
            say(f"{why}; its partial output was removed and {out} is as it was")
            (interrupt or error).reported = True  # the one line main would print otherwise
            if interrupt is not None and interrupt is not error:
                raise interrupt from None
            raise
        finally:
            if not staged.committed:
                staged.discard()


def figure_options(args) -> dict:
    """The figure options of run, plot and compare (formats, size, dpi); UsageError for a
    bad one."""
    if not 1 <= args.dpi <= MAX_DPI:
        raise UsageError(f"--dpi must be in [1, {MAX_DPI}], got {args.dpi}")
    from ..report.figure_size import parse_figure_size, parse_formats

    try:
        formats = None if args.formats is None else parse_formats(args.formats)
        return {"formats": formats, "dpi": args.dpi, "size": parse_figure_size(args.figure_size)}
    except ValueError as error:
        raise UsageError(str(error)) from None


def load_plugins(paths) -> None:
    """Import the --plugin files (their laws registered); UsageError naming a bad one."""
    from ..core.laws import load_plugin

    for path in paths or ():
        try:
            load_plugin(path)
        except ValueError as error:
            raise UsageError(f"--plugin {error}") from None


def folder_name(name: str, limit: int = 64) -> str:
    """A scenario name made a safe folder name: letters, digits, ".", "_" and "-" only (any
    other character, "/" included, becomes "_"), no leading "." or "-", at most `limit`
    characters; "scenario" when nothing is left. An absolute name or one with "../.."
    cannot write outside out/."""
    safe = "".join(c if c.isascii() and (c.isalnum() or c in "._-") else "_" for c in name)
    safe = safe.lstrip(".-")[:limit]
    return safe or "scenario"
