"""Run every controller from every random initial pose, in parallel.

One task per (trial, controller): :func:`run_trial`, a top-level function of a picklable
:class:`TrialTask`, so local processes (``spawn``), a Dask cluster or this process run it
alike. It draws trial i's pose (:mod:`.sampling`: seeded by (seed, i) only), runs the
Drake diagram (:func:`ivs_drake.drake.run.run_drake`, ``mode`` "ideal" or "rendered") and
turns :func:`ivs_drake.report.metrics.run_metrics` into one row (:data:`COLUMNS`). Any
exception of a trial becomes a row with status "error" and its one-line message; it never
stops the campaign.

Success of a row: status "converged", every mark visible in every frame, no mark ever
hidden, and (with an arm) every joint kept off its limits (min_joint_limit_margin_rad > 0).

Sweeps (:mod:`.sweeps`): with ``levels``, every (trial, controller) runs once per level, on
the scenario at that level, from a pose drawn valid for the true camera of every level of
its sweep (:func:`.sweeps.judging_truths`); the rows' ``sweep`` and ``level`` columns name
it (empty without sweeps).

Local processes get the planned law's tasks first (the long ones: the plan), the
others after them, so that the short runs fill the last gaps of the pool.

Nothing finished is lost: every row goes to ``on_row`` (in this process) as soon as it
finishes, and ``skip`` leaves out rows already finished (:func:`row_key`), which is how
``ivs-drake campaign --resume`` continues a campaign (:mod:`.store`). Local processes
(``spawn``) ignore SIGINT (this process handles it) and exit when this process is gone;
an interrupt (KeyboardInterrupt, or any exception) terminates them before it propagates.
A local worker process that dies (killed, ``os._exit``, a segfault) breaks its pool: the
trials that had started in it and not finished are rerun each alone in a process of its
own, where one that dies again becomes an "error" row naming the exit; every other trial
is resubmitted to a new pool. On Dask, the campaign fails (:class:`CampaignError`) when the
scheduler has had no worker for ``no_worker_timeout_s``.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..core.laws import law_spec
from ..core.rotation import thetau_from_rotation
from ..scenario import Scenario, choices
from .columns import COLUMNS, POSE_COLUMNS
from .sampling import NoValidPose, PoseRanges, reasons_text, trial_noise_seed, trial_scenario
from .sweeps import judging_truths

#: Pools rebuilt in a row after a worker died before starting any trial, before giving up.
MAX_FRUITLESS_REBUILDS = 3


class CampaignError(RuntimeError):
    """The campaign cannot go on (no Dask worker left, local workers dying before any
    trial); the rows finished so far were passed to ``on_row``."""


@dataclass(frozen=True)
class TrialTask:
    """One (trial, controller) of a campaign. simulate: None (run_drake) or a picklable
    callable(scenario, mode, controller, potentials) -> RunResult (a test hook). sweep,
    level: the sweep level's names (None without sweeps; scenario is already at it).
    truths: the true cameras (TruthConfig's) the drawn first image must show whole
    (:func:`.sampling.draw_initial_pose`; None: scenario.truth; with sweeps, every level's
    of the sweep, :func:`.sweeps.judging_truths`)."""

    scenario: Scenario
    seed: int
    trial: int
    controller: str
    mode: str
    ranges: PoseRanges
    simulate: Callable | None = None
    sweep: str | None = None
    level: str | None = None
    truths: tuple | None = None


def simulate_drake(scenario: Scenario, mode: str, controller: str, potentials):
    """The default simulation of a trial: the Drake diagram, without a viewer."""
    from ..drake.run import run_drake

    return run_drake(scenario, mode=mode, controller=controller, potentials=potentials)


def run_trial(task: TrialTask) -> dict:
    """The row of one (trial, controller); never raises (a crash is an "error" row)."""
    start = time.perf_counter()
    row = _base_row(task)
    row["success"] = False
    try:
        scenario, pose = _trial_scenario(task.scenario, task.seed, task.trial, task.ranges,
                                         task.truths)
        p, thetau = scenario.poses.X_TC_initial.translation_m, \
            scenario.poses.X_TC_initial.thetau_rad
        row.update(zip(POSE_COLUMNS, (*p, *thetau)))
        R_DC = scenario.X_TD()[:3, :3].T @ pose.X_TC[:3, :3]
        row.update(offset_m=pose.offset_m, tilt_deg=pose.tilt_deg, roll_deg=pose.roll_deg,
                   initial_rotation_deg=math.degrees(np.linalg.norm(
                       thetau_from_rotation(R_DC))),
                   redraws=pose.redraws, redraw_reasons=reasons_text(pose.refusals),
                   obstacles=",".join(pose.obstacles) or None)
        potentials = scenario.planner.potentials if law_spec(task.controller).tracks_plan \
            else None
        row["potentials"] = potentials
        run = (task.simulate or simulate_drake)(scenario, task.mode, task.controller,
                                                potentials)
        from ..report.metrics import run_metrics
        from ..servo.supervisor import honest_metrics

        row.update(row_figures(honest_metrics(run_metrics(
            run, scenario, mode=task.mode, potentials=potentials, controller=task.controller))))
    except NoValidPose as error:  # every candidate refused: the row says why
        row.update(status="error", success=False, error=one_line(error),
                   redraws=len(error.refusals), redraw_reasons=reasons_text(error.refusals))
    except Exception as error:  # noqa: BLE001 (any crash becomes a failed row)
        row.update(status="error", success=False, error=one_line(error))
    row["wall_time_s"] = time.perf_counter() - start
    return row


#: trial_scenario, kept for the trials this process ran last: a trial's controllers (run
#: one after the other, or spread over the workers, the planned ones first) draw the same
#: pose. The key is the (frozen, hashable) scenario by value, so that a task's unpickled
#: copy finds it.
_trial_scenario = lru_cache(maxsize=128)(trial_scenario)


def row_figures(metrics: dict) -> dict:
    """The row's outcome columns from a run_metrics dict (nothing recomputed)."""
    run, plan = metrics["run"], metrics["plan"]
    hidden = sum(run["hidden_mark_frames"].values())
    path, straight = run["camera_path_length_m"], run["straight_line_length_m"]
    margin = run["min_joint_limit_margin_rad"]
    success = (run["status"] == "converged" and run["frames"] > 0
               and run["frames_all_marks_visible"] == run["frames"] and hidden == 0
               and (margin is None or margin > 0))
    stage_one = plan["stage_one"] or {}
    return {"status": run["status"], "success": success, "plan_status": plan["status"],
            "plan_stage": plan["stage"],
            "global_stage_ran": None if plan["stage"] is None else plan["global"] is not None,
            "stage_one_status": stage_one.get("status"),
            "reconstruction_chosen_by": (plan["reconstruction"] or {}).get("chosen_by"),
            "final_error_px": run["final_error_px"],
            "max_tracking_error_px": run["max_tracking_error_px"],
            "final_translation_error_m": run["final_translation_error_m"],
            "final_rotation_error_deg": run["final_rotation_error_deg"],
            "path_ratio": path / straight if path is not None and straight > 0 else None,
            "frames": run["frames"], "frames_all_marks_visible": run["frames_all_marks_visible"],
            "hidden_frames": hidden, "fov_margin_px": run["min_border_margin_px"],
            "min_joint_limit_margin_rad": margin, "message": one_line(run["message"])}


def run_campaign(scenario: Scenario, *, trials: int, seed: int, mode: str = "ideal",
                 controllers=None, ranges: PoseRanges | None = None, workers: int | None = None,
                 client=None, progress: Callable | None = None,
                 simulate: Callable | None = None, levels=None, skip=(),
                 on_row: Callable | None = None,
                 no_worker_timeout_s: float = 5.0) -> list[dict]:
    """Run every controller from every drawn pose; the rows it ran, sorted by (level,
    trial, controller).

    Args:
        scenario: the task (its initial pose is the centre of the distribution; it needs
            a robot section). trials (>= 1) initial poses, seeded by ``seed`` (int >= 0).
        mode: "ideal" or "rendered" (ivs_drake.scenario.choices.MODES). controllers: names from
            ivs_drake.scenario.choices.CONTROLLERS (None: all of them). ranges: the distribution
            (None: PoseRanges()).
        workers: local processes (None: os.cpu_count(); 1: this process, no pool).
        client: a dask.distributed Client; when given, the trials run there instead.
        progress: optional callable(done, total) after each finished row (skipped rows
            count as done).
        simulate: optional picklable hook replacing run_drake (see TrialTask).
        levels: optional sweep levels (:func:`.sweeps.sweep_levels`): every trial and
            controller at each level (None: the scenario as it is, no sweep).
        skip: keys (:func:`row_key`) of rows already finished: not run again.
        on_row: optional callable(row), in this process, as each row finishes (in the
            order they finish), before progress.
        no_worker_timeout_s: with ``client``: CampaignError when the scheduler has had no
            worker (or did not answer) for that many seconds.
    """
    controllers = check_controllers(controllers)
    ranges = PoseRanges() if ranges is None else ranges
    _check_inputs(scenario, trials, seed, mode, ranges, workers)
    scenario = _with_placed_base(scenario)  # robot.X_WBase None: placed once for every trial
    at_levels = [(None, scenario)] if levels is None else \
        [(level, level.apply(scenario)) for level in levels]
    names = [(None, None) if level is None else (level.sweep, level.label)
             for level, _ in at_levels]
    if not names or len(set(names)) != len(names):
        raise ValueError("levels: empty or repeated (sweep, label)")
    truths = [None] if levels is None else judging_truths(scenario, levels)
    skip = set(skip)
    tasks = [TrialTask(at, seed, trial, controller, mode, ranges, simulate, *name, judged)
             for name, (_, at), judged in zip(names, at_levels, truths, strict=True)
             for trial in range(trials) for controller in controllers]
    total = len(tasks)
    tasks = [task for task in tasks if task_key(task) not in skip]
    report = progress or (lambda done, total: None)
    rows = []

    def emit(row: dict) -> None:
        rows.append(row)
        if on_row is not None:
            on_row(row)
        report(total - len(tasks) + len(rows), total)

    report(total - len(tasks), total)
    if not tasks:
        pass
    elif client is not None:
        _run_dask(client, tasks, emit, no_worker_timeout_s)
    elif (workers or os.cpu_count() or 1) == 1 or len(tasks) == 1:
        for task in tasks:
            emit(run_trial(task))
    else:
        # The planned law's runs are the long ones (the plan): submitted first, the short
        # runs then fill the workers' last gaps (longest first balances a pool best).
        _run_processes(sorted(tasks, key=lambda task: task.controller != "planned"),
                       min(workers or os.cpu_count(), len(tasks)), emit)
    return sorted(rows, key=lambda row: (names.index((row["sweep"], row["level"])),
                                         row["trial"], controllers.index(row["controller"])))


def task_key(task: TrialTask) -> tuple:
    """(trial, controller, sweep, level) of a task: what identifies its row."""
    return (task.trial, task.controller, task.sweep, task.level)


def row_key(row: dict) -> tuple:
    """(trial, controller, sweep, level) of a row (sweep and level None without sweeps)."""
    return (int(row["trial"]), row["controller"], row["sweep"], row["level"])


def check_controllers(controllers) -> list[str]:
    """The controllers as a list (None: all of choices.CONTROLLERS); ValueError naming an
    unknown one, or when the list is empty or repeats a name."""
    if controllers is None:
        return list(choices.CONTROLLERS)
    controllers = [choices.check_option(f"controllers[{k}]", controller, choices.CONTROLLERS)
                   for k, controller in enumerate(controllers)]
    if not controllers or len(set(controllers)) != len(controllers):
        raise ValueError(f"controllers: empty or repeated names, got {controllers}")
    return controllers


def one_line(error) -> str:
    """'Type: first line' of an exception, or the first line of a message."""
    if isinstance(error, BaseException):
        text = str(error).strip().splitlines()
        return f"{type(error).__name__}: {text[0] if text else ''}".rstrip(": ")
    lines = str(error or "").strip().splitlines()
    return lines[0] if lines else ""


def _run_processes(tasks, workers, emit) -> None:
    """Run tasks on ``workers`` spawned processes; a dead worker costs only its own trial
    (module docstring). A marker file per task, written by the worker as the trial starts,
    tells which unfinished trials a broken pool was running."""
    remaining = dict(enumerate(tasks))
    fruitless = 0
    with tempfile.TemporaryDirectory(prefix="ivs-drake-campaign-") as marks:
        while remaining:
            if not _run_pool(remaining, min(workers, len(remaining)), Path(marks), emit):
                return
            suspects = {i: remaining.pop(i) for i in list(remaining)
                        if (Path(marks) / str(i)).exists()}
            if suspects:
                fruitless = 0
                _run_each_alone(list(suspects.values()), workers, emit)
                continue
            fruitless += 1
            if fruitless >= MAX_FRUITLESS_REBUILDS:
                raise CampaignError(f"local worker processes died {fruitless} times in a row "
                                    "before starting a trial")


def _run_pool(remaining: dict, workers: int, marks: Path, emit) -> bool:
    """Submit every remaining task to a new pool; emit (and drop from ``remaining``) each
    finished row. True when a worker died (the pool broke): the tasks left in
    ``remaining`` did not finish."""
    pool = _new_pool(workers)
    broken = False
    try:
        futures = {pool.submit(_run_marked, task, str(marks / str(i))): i
                   for i, task in remaining.items()}
        for future in as_completed(futures):
            i = futures[future]
            try:
                row = future.result()
            except BrokenProcessPool:
                broken = True
                continue
            except Exception as error:  # noqa: BLE001 (e.g. a row that cannot be pickled)
                row = _error_row(remaining[i], error)
            del remaining[i]
            emit(row)
    except BaseException:
        _stop_pool(pool, kill=True)
        raise
    _stop_pool(pool, kill=False)
    return broken


def _run_each_alone(tasks, workers, emit) -> None:
    """Run each task in a pool of one process of its own (``workers`` at a time): a task
    whose process dies is an "error" row naming how it died."""
    for first in range(0, len(tasks), workers):
        batch = tasks[first:first + workers]
        pools = [_new_pool(1) for _ in batch]
        try:
            futures = {}
            for pool, task in zip(pools, batch):
                future = pool.submit(run_trial, task)
                futures[future] = task, list((getattr(pool, "_processes", None) or {}).values())
            for future in as_completed(futures):
                task, processes = futures[future]
                try:
                    row = future.result()
                except BrokenProcessPool:
                    row = _error_row(task, "worker process died while running this trial "
                                           f"({_how_it_ended(processes)})")
                except Exception as error:  # noqa: BLE001
                    row = _error_row(task, error)
                emit(row)
        except BaseException:
            for pool in pools:
                _stop_pool(pool, kill=True)
            raise
        for pool in pools:
            _stop_pool(pool, kill=False)


def _new_pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(
        "spawn"), initializer=_init_worker, initargs=(os.getpid(),))


def _stop_pool(pool: ProcessPoolExecutor, *, kill: bool) -> None:
    """Shut the pool down; with ``kill``, cancel what is queued and terminate its
    processes (SIGTERM, then SIGKILL after 5 s) instead of waiting for them."""
    if not kill:
        pool.shutdown(wait=True)
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + 5.0
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(1.0)


def _how_it_ended(processes) -> str:
    """'killed by SIGKILL', 'exit code 1', ... of a dead pool's process."""
    for process in processes:
        deadline = time.monotonic() + 5.0
        process.join(5.0)
        code = process.exitcode
        # The pool's own thread may be reaping the process at the same moment: our wait then
        # finds no child (ECHILD) and reads no code until that thread has stored it.
        while code is None and time.monotonic() < deadline:
            time.sleep(0.01)
            code = process.exitcode
        if code is None:
            continue
        if code < 0:
            try:
                return f"killed by {signal.Signals(-code).name}"
            except ValueError:
                return f"killed by signal {-code}"
        return f"exit code {code}"
    return "exit unknown"


def _init_worker(parent_pid: int) -> None:
    """In each local worker: leave SIGINT to the campaign's process (which stops the pool),
    and exit when that process is gone (e.g. killed), so that no worker is orphaned."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="ivs-drake-parent-watch", daemon=True).start()


def _run_marked(task: TrialTask, marker: str) -> dict:
    """run_trial, after creating the file ``marker`` (the trial has started)."""
    Path(marker).touch()
    return run_trial(task)


def _run_dask(client, tasks, emit, no_worker_timeout_s: float) -> None:
    """Run the tasks on the client's cluster; CampaignError when the scheduler has had no
    worker (or has not answered) for no_worker_timeout_s seconds."""
    from distributed import as_completed as dask_completed

    futures = {client.submit(run_trial, task, pure=False): task for task in tasks}
    pending = dask_completed(list(futures))
    poll_s = min(1.0, max(0.05, no_worker_timeout_s / 5))
    alone_since, checked = None, 0.0
    while not pending.is_empty():
        ready = pending.next_batch(block=False)
        for future in ready:
            if future.cancelled():  # the client cancels every future when it loses the link
                raise CampaignError("the Dask client lost the connection to the scheduler")
            emit(_result_or_error_row(future, futures[future]))
        if ready:
            continue
        now = time.monotonic()
        if now - checked >= poll_s:
            checked = now
            workers = _dask_workers(client, poll_s)
            if workers:
                alone_since = None
            else:
                alone_since = now if alone_since is None else alone_since
                if now - alone_since >= no_worker_timeout_s:
                    raise CampaignError(("the Dask scheduler has had no worker" if workers == 0
                                         else "the Dask scheduler has not answered")
                                        + f" for {no_worker_timeout_s:g} s")
        time.sleep(min(0.05, poll_s))


def _dask_workers(client, timeout_s: float) -> int | None:
    """The number of workers the scheduler has, None when it does not answer in time."""
    try:
        return len(client.nthreads(callback_timeout=timeout_s))
    except Exception:  # noqa: BLE001 (a lost scheduler: OSError, TimeoutError, CommClosed)
        return None


def _result_or_error_row(future, task) -> dict:
    """The future's row, or an "error" row when the worker itself failed (e.g. died)."""
    try:
        return future.result()
    except Exception as error:  # noqa: BLE001
        return _error_row(task, error)


def _error_row(task: TrialTask, error) -> dict:
    """The "error" row of a task that produced no row (error: an exception or a message)."""
    row = _base_row(task)
    row.update(status="error", success=False, error=one_line(error))
    return row


def _base_row(task: TrialTask) -> dict:
    """A row with the task's identity filled in, every other column None."""
    row = dict.fromkeys(COLUMNS)
    row.update(trial=task.trial, controller=task.controller, sweep=task.sweep,
               level=task.level, seed=task.seed, mode=task.mode,
               noise_seed=trial_noise_seed(task.seed, task.trial))
    return row


def _with_placed_base(scenario: Scenario) -> Scenario:
    """The scenario with its arm's base placed (ivs_drake.drake.base_placement)."""
    from ..drake.base_placement import with_placed_base

    return with_placed_base(scenario)


def _check_inputs(scenario, trials, seed, mode, ranges, workers) -> None:
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    if scenario.robot is None:
        raise ValueError(f"scenario {scenario.name!r}: robot: missing (the Drake diagram "
                         "needs the arm's placement)")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials must be an int >= 1, got {trials!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an int >= 0, got {seed!r}")
    choices.check_option("mode", mode, choices.MODES)
    if not isinstance(ranges, PoseRanges):
        raise TypeError(f"ranges must be a PoseRanges, got {type(ranges).__name__}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be an int >= 1 or None, got {workers!r}")
