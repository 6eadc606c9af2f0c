"""One trial of a campaign: a (trial, controller) run into its row.

:func:`run_trial` is a top-level function of a picklable :class:`TrialTask`, so local
processes (``spawn``, :mod:`.local_pool`), a Dask cluster (:mod:`.dask_pool`) or this
process run it alike. It draws trial i's pose (:mod:`.sampling`: seeded by (seed, i)
only), runs the Drake diagram (:func:`ivs_drake.drake.run.run_drake`, ``mode`` "ideal" or
"rendered") and turns :func:`ivs_drake.report.metrics.run_metrics` into one row
(:mod:`.rows`). Any exception of a trial becomes a row with status "error" and its
one-line message; it never stops the campaign.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..core.laws import law_spec
from ..core.rotation import thetau_from_rotation
from ..scenario import Scenario
from .columns import POSE_COLUMNS
from .rows import base_row, one_line, row_figures
from .sampling import NoValidPose, PoseRanges, reasons_text, trial_scenario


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
    row = base_row(task)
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


