"""A campaign's row: its identity, its outcome columns and its success.

The columns and their definitions are :mod:`.columns`' (trials.csv's order); this module
fills them. :func:`base_row` is a task's identity (trial, controller, sweep, level, seed,
mode, the trial's noise seed), every other column None; :func:`row_figures` the outcome
columns from a run's :func:`ivs_drake.report.metrics.run_metrics` (nothing recomputed);
:func:`error_row` the row of a task that produced none; :func:`row_key` what identifies a
row (the store resumes a campaign by it).

Success of a row: status "converged", every mark visible in every frame, no mark ever
hidden, and (with an arm) every joint kept off its limits (min_joint_limit_margin_rad > 0).
"""

from __future__ import annotations

from .columns import COLUMNS
from .sampling import trial_noise_seed


def row_key(row: dict) -> tuple:
    """(trial, controller, sweep, level) of a row (sweep and level None without sweeps)."""
    return (int(row["trial"]), row["controller"], row["sweep"], row["level"])


def task_key(task) -> tuple:
    """(trial, controller, sweep, level) of a task (a :class:`.trials.TrialTask`): the
    :func:`row_key` of its row."""
    return (task.trial, task.controller, task.sweep, task.level)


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


def one_line(error) -> str:
    """'Type: first line' of an exception, or the first line of a message."""
    if isinstance(error, BaseException):
        text = str(error).strip().splitlines()
        return f"{type(error).__name__}: {text[0] if text else ''}".rstrip(": ")
    lines = str(error or "").strip().splitlines()
    return lines[0] if lines else ""


def error_row(task, error) -> dict:
    """The "error" row of a task (a :class:`.trials.TrialTask`) that produced no row
    (error: an exception or a message)."""
    row = base_row(task)
    row.update(status="error", success=False, error=one_line(error))
    return row


def base_row(task) -> dict:
    """A row with the task's (a :class:`.trials.TrialTask`) identity filled in, every other
    column None."""
    row = dict.fromkeys(COLUMNS)
    row.update(trial=task.trial, controller=task.controller, sweep=task.sweep,
               level=task.level, seed=task.seed, mode=task.mode,
               noise_seed=trial_noise_seed(task.seed, task.trial))
    return row
