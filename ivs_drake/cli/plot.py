"""``ivs-drake plot RUN_DIR`` and ``ivs-drake compare RUN_DIR...``: a run's figures again,
and runs overlaid."""

from __future__ import annotations

import contextlib

from .common import figure_options, hold_lock
from .errors import EXIT_OK, UsageError


def plot_command(args) -> int:
    """``plot RUN_DIR`` (:func:`ivs_drake.report.replot.replot`) and ``compare RUN_DIR...``
    (:func:`ivs_drake.report.compare.compare_runs`), holding --out's lock."""
    figures = figure_options(args)
    from ..report.timeseries import SeriesError, check_run_folder

    out = args.out if args.out is not None else args.run_dir
    try:  # before the lock, which creates --out's parent (read again under the lock)
        for folder in [args.run_dir] if args.command == "plot" else args.run_dirs:
            check_run_folder(folder)
    except SeriesError as error:
        raise UsageError(str(error)) from None
    with contextlib.ExitStack() as stack:
        hold_lock(stack, out)
        try:
            if args.command == "plot":
                from ..report.replot import replot

                written = replot(args.run_dir, out, **figures)
            else:
                from ..report.compare import compare_runs

                written = compare_runs(args.run_dirs, out, **{
                    **figures, "formats": figures["formats"] or ("png",)})
        except SeriesError as error:
            raise UsageError(str(error)) from None
        except OSError as error:
            raise UsageError(f"--out {out}: cannot write there ({error.strerror})") from None
    print(f"{len(written)} files -> {out}")
    return EXIT_OK
