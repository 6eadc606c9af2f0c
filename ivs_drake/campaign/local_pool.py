"""The campaign's local process pool: trials on spawned processes, a dead worker costing
only its own trial.

Local processes (``spawn``) ignore SIGINT (the campaign's process handles it) and exit
when that process is gone; an interrupt (KeyboardInterrupt, or any exception) terminates
them before it propagates. A local worker process that dies (killed, ``os._exit``, a
segfault) breaks its pool: the trials that had started in it and not finished are rerun
each alone in a process of its own, where one that dies again becomes an "error" row
naming the exit; every other trial is resubmitted to a new pool.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .rows import error_row
from .trials import CampaignError, TrialTask, run_trial

#: Pools rebuilt in a row after a worker died before starting any trial, before giving up.
MAX_FRUITLESS_REBUILDS = 3


def run_processes(tasks, workers, emit) -> None:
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
                row = error_row(remaining[i], error)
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
                    row = error_row(task, "worker process died while running this trial "
                                           f"({_how_it_ended(processes)})")
                except Exception as error:  # noqa: BLE001
                    row = error_row(task, error)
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


