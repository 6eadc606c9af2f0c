"""``ivs-drake campaign``: every controller from many random initial poses, rows appended to
--out's trials.csv as trials finish (``--resume`` continues)."""

from __future__ import annotations

import contextlib
import math
import signal
import sys
from pathlib import Path

from ..interrupts import Interrupted, interrupt_in, signals_interrupt
from ..progress import CampaignBar
from ..terminal import print_line, say
from .common import check_rendered, drake_scenario, folder_name, hold_lock, placed, with_options
from .errors import EXIT_FAILED, EXIT_OK, UsageError

MAX_TRIALS = 100_000  # campaign --trials (each trial is kept in memory until the summary)


MAX_WORKERS = 256  # campaign --workers (local processes)


MAX_ATTEMPTS = 100_000  # campaign --max-attempts (candidate poses per trial)


MAX_RADIUS_M = 10.0  # campaign --radius-m (the arm reaches less than a metre)


def campaign_command(args) -> int:
    """``campaign``: its options checked (UsageError before anything runs), the scenario
    loaded once (its base placed, --mode and --renderer in its fields), then the campaign
    into --out under its lock."""
    from ..campaign import PoseRanges
    from ..campaign.runner import check_controllers
    from ..campaign.scheduler import scheduler_address
    from ..campaign.sweeps import sweep_levels

    if args.scheduler is not None:  # before anything runs
        if args.workers is not None:
            raise UsageError("--workers applies to local processes, not with --scheduler "
                             "(the scheduler's workers run the trials)")
        try:
            args.scheduler = scheduler_address(args.scheduler)
        except ValueError as error:
            raise UsageError(str(error)) from None
    scenario = placed(drake_scenario(args.scenario))[1]  # once: the trials share it
    try:
        controllers = check_controllers(
            None if args.controllers is None
            else [name for item in args.controllers for name in item.split(",") if name])
        ranges = PoseRanges(args.radius_m, args.tilt_deg, args.roll_deg, args.max_attempts,
                            args.stratify_roll, args.obstacles)
        levels = None if args.sweep is None else sweep_levels(scenario, args.sweep)
    except ValueError as error:
        raise UsageError(str(error)) from None
    scenario = with_options(scenario, {"mode": args.mode, "renderer": args.renderer})
    check_rendered(scenario, args.renderer)
    if not 1 <= args.trials <= MAX_TRIALS:
        raise UsageError(f"--trials must be in [1, {MAX_TRIALS}], got {args.trials}")
    if not (math.isfinite(args.scheduler_timeout_s) and args.scheduler_timeout_s > 0):
        raise UsageError("--scheduler-timeout-s must be finite and > 0, got "
                         f"{args.scheduler_timeout_s}")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise UsageError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    if args.max_attempts > MAX_ATTEMPTS:
        raise UsageError(f"--max-attempts must be <= {MAX_ATTEMPTS}, got {args.max_attempts}")
    if args.radius_m > MAX_RADIUS_M:
        raise UsageError(f"--radius-m must be <= {MAX_RADIUS_M:g} m, got {args.radius_m}")
    out = args.out or Path("out") / (f"campaign-{folder_name(scenario.name)}-{args.mode}-"
                                     f"seed{args.seed}")
    with contextlib.ExitStack() as stack:
        hold_lock(stack, out)
        return _campaign_in(args, scenario, controllers, ranges, levels, out)


def _campaign_in(args, scenario, controllers, ranges, levels, out) -> int:
    """The campaign of :func:`campaign_command` into ``out``, whose lock the caller holds."""
    from ..campaign import campaign_params, connect_scheduler
    from ..campaign.store import CampaignFolder, check_writable

    runs = args.trials * len(controllers) * (len(levels) if levels else 1)
    params = campaign_params(scenario, source=args.scenario, trials=args.trials, seed=args.seed,
                             mode=args.mode, controllers=controllers, ranges=ranges,
                             workers=None if args.scheduler else args.workers,
                             scheduler=args.scheduler, levels=levels)
    try:
        check_writable(out, runs)  # before anything runs (the scheduler too)
    except ValueError as error:
        raise UsageError(f"--out {error}") from None
    client = None
    if args.scheduler:
        try:
            client = connect_scheduler(args.scheduler, args.scheduler_timeout_s)
        except ValueError as error:
            raise UsageError(str(error)) from None
    try:
        try:
            folder = CampaignFolder.open(out, params, resume=args.resume, runs=runs)
        except ValueError as error:
            raise UsageError(f"--out {error}") from None
        print(f"{scenario.name}: campaign of {args.trials} trials x {len(controllers)} "
              "controllers" + (f" x {len(levels)} sweep levels" if levels else "") + ", "
              f"{args.mode} mode, seed {args.seed}, "
              + (f"scheduler {args.scheduler}" if client else f"{args.workers or 'all'} workers")
              + (f"; resumed: {folder.resumed} of {runs} runs already done" if args.resume
                 else ""), file=sys.stderr)
        code = _run_trials(args, scenario, controllers, ranges, levels, folder, client, runs)
        if code is not None:
            return code
    finally:
        if client is not None:
            client.close()
    return _finish(folder, out)


def _run_trials(args, scenario, controllers, ranges, levels, folder, client, runs):
    """Run the campaign's trials into ``folder`` (None), or the exit code of a campaign cut
    short (a signal, no worker left, a full disk), said in one line with the rows kept."""
    from ..campaign import CampaignError, run_campaign
    from ..campaign.store import read_rows

    bar = CampaignBar()

    def stopped(why: str) -> str:
        folder.close()
        bar.end()
        kept = len(read_rows(folder.csv_path))
        return (f"{why}; {kept} of {runs} runs kept in {folder.csv_path} (--resume "
                "continues the campaign)")

    try:
        with signals_interrupt():
            run_campaign(scenario, trials=args.trials, seed=args.seed, mode=args.mode,
                         controllers=controllers, ranges=ranges, workers=args.workers,
                         client=client, progress=bar, levels=levels,
                         skip=folder.finished_keys(), on_row=folder.append,
                         no_worker_timeout_s=args.scheduler_timeout_s)
    except Interrupted as interrupt:
        say(stopped(f"interrupted by {interrupt.name}"))
        return 128 + interrupt.signum
    except KeyboardInterrupt:
        say(stopped("interrupted"))
        return 128 + signal.SIGINT
    except CampaignError as error:
        say(f"error: {stopped(str(error))}")
        return EXIT_FAILED
    except OSError as error:  # e.g. the disk filled up while appending a row
        why = f"cannot write {error.filename or folder.csv_path} ({error.strerror})"
        try:
            message = stopped(why)
        except OSError:
            message = why
        say(f"error: {message}")
        return EXIT_FAILED
    except ValueError as error:
        raise UsageError(str(error)) from None
    except Exception as error:  # e.g. an ImportError: a signal during a module's start
        interrupt = interrupt_in(error)
        if not isinstance(interrupt, Interrupted):
            raise
        say(stopped(f"interrupted by {interrupt.name}"))
        return 128 + interrupt.signum
    return None


def _finish(folder, out) -> int:
    """Write the campaign's outputs and print its summary lines."""
    from ..campaign import summarize, summarize_sweeps

    try:
        folder.finish()
    except OSError as error:  # e.g. the disk filled up; the rows are all in trials.csv
        say(f"error: cannot write the outputs in {out} ({error.strerror}); every run is in "
            f"{folder.csv_path} (--resume writes them)")
        return EXIT_FAILED
    rows = folder.rows
    for controller, stats in summarize(rows).items():
        print_line(f"{controller}: {stats['successes']}/{stats['trials']} succeeded")
    for sweep, by_level in summarize_sweeps(rows).items():
        for level, cells in by_level.items():
            print_line(f"sweep {sweep}, {level}: " + ", ".join(
                f"{c} {cell['successes']}/{cell['trials']}" for c, cell in cells.items()))
    print_line(f"-> {out}")
    return EXIT_OK
