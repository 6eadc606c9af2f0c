"""Run every controller from every random initial pose, in parallel: the orchestration.

One task per (trial, controller), :class:`.trials.TrialTask`, run by :func:`.trials.run_trial`
into one row (:mod:`.rows`: the columns, success). The tasks run in this process, on
local processes (:mod:`.local_pool`) or on a Dask cluster (:mod:`.dask_pool`).

Sweeps (:mod:`.sweeps`): with ``levels``, every (trial, controller) runs once per level, on
the scenario at that level, from a pose drawn valid for the true camera of every level of
its sweep (:func:`.sweeps.judging_truths`); the rows' ``sweep`` and ``level`` columns name
it (empty without sweeps).

Local processes get the planned law's tasks first (the long ones: the plan), the
others after them, so that the short runs fill the last gaps of the pool.

Nothing finished is lost: every row goes to ``on_row`` (in this process) as soon as it
finishes, and ``skip`` leaves out rows already finished (:func:`.rows.row_key`), which is
how ``ivs-drake campaign --resume`` continues a campaign (:mod:`.store`).
"""

from __future__ import annotations

import os
from collections.abc import Callable

from ..scenario import Scenario, choices
from .dask_pool import run_dask
from .local_pool import run_processes
from .rows import task_key
from .sampling import PoseRanges
from .sweeps import judging_truths
from .trials import CampaignError, TrialTask, run_trial  # noqa: F401 (CampaignError re-exported)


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
        run_dask(client, tasks, emit, no_worker_timeout_s)
    elif (workers or os.cpu_count() or 1) == 1 or len(tasks) == 1:
        for task in tasks:
            emit(run_trial(task))
    else:
        # The planned law's runs are the long ones (the plan): submitted first, the short
        # runs then fill the workers' last gaps (longest first balances a pool best).
        run_processes(sorted(tasks, key=lambda task: task.controller != "planned"),
                       min(workers or os.cpu_count(), len(tasks)), emit)
    return sorted(rows, key=lambda row: (names.index((row["sweep"], row["level"])),
                                         row["trial"], controllers.index(row["controller"])))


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
