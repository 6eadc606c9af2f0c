"""Figures of merit of one run, as a JSON-serializable dict.

Works on a :class:`~ivs_drake.servo.records.RunResult` of the ideal loop (``run_ideal``) or of
the Drake diagram (``run_drake``, ideal or rendered camera). Every value is a plain
float, int, str, list, dict or ``null`` (never NaN): a quantity that does not exist for a
run (no plan, no frame, no arm) is ``null``. Pixels: the image frame, u right, v down.
Marks are named by their paper id (1..n).

Top level:

- ``scenario``: the scenario's name; ``mode``, ``potentials``, ``controller``: labels of
  how the run was made, as given by the caller: "rendered" | "ideal" (a Drake run's
  scenario.run.mode) or "ideal-loop" (``run_ideal``: ``scenario.choices.RECORD_MODES``, any
  other refused); "both" | "visibility" | "none" | null; "planned" | "ibvs-...".
- ``occlusion_truth``: how the ground truth judged which marks were hidden: "label_image"
  (a rendered run with truth.label_image: under half of a mark's expected area shows in the
  label image) or "ray_cast" (the segment from the camera to the mark's centre meets a
  plate).
- ``statuses``: the documented run statuses (``supervisor.RUN_STATUSES``; "converged" is
  success, any other a failure); ``plan_statuses``: those of a plan
  (``core.plan.PLAN_STATUSES``).

``plan`` (every field null when the run has no plan: classic IBVS, or no first image):

- ``status``, ``message``: the planner's outcome; ``iterations``: steps taken (N - 1 for
  N configurations); ``time_s``: planning wall time.
- ``min_border_margin_px``: smallest distance of any predicted feature to the image
  border over the plan (negative: outside the image).
- ``min_occlusion_distance_px``: smallest signed image distance of any guarded mark to
  its guarded part's hull over the plan (negative: inside the hull, i.e. occluded);
  ``min_occlusion_distance_per_pair_px``: the same per guarded pair, keyed "7:P1".
- ``hidden_marks``: sorted ids of the marks hidden at some planned pose by the ground
  truth (``plan_truth.hidden_along_plan``: the planned poses placed with the true d*,
  ray casting against the plates) -- how a plan is judged, never seen by the planner.
- ``stage``: which stage produced the path, ``potential_field`` (the paper's) or ``global``;
  ``stage_one``: {status, message, time_s} of stage one when the global stage took over;
  ``global``: the global stage's {method, iterations, restarts, time_s, nodes, lengths}
  (null when it did not run).
- ``guarded_pairs``: the guarded pairs the planner used, ["7:P1", ...] (``auto``: found from
  the reconstruction).
- ``constraint_margins``: per constraint (border, occlusion, depth, facing), the smallest
  slack along the densely checked path (px, px, depth ratio, degrees; null: not enforced);
  ``constraint_extremes``: the smallest border margin (px), occlusion distance (px) and
  depth ratio, and the largest view angle (deg) along it; ``violation``: the first
  enforced constraint the path fails, told by its worst violation and where ('' when none);
  ``violations``: per constraint, enforced or not, its worst violation ('' when none), whose
  slack is that constraint's ``constraint_margins`` entry: every plan is judged on
  every constraint, and ``status`` says the first one failed (e.g. ``fov_exit`` for Fig. 5,
  whose attraction-only plan is still run, with a warning); ``warnings``: what the plan was
  accepted despite: every warning, the d*-range findings among them (the d* scales of
  robot.d_star_uncertainty at which the arm could not follow a plan it follows at the
  estimate: ``drake.joint_path_check.is_d_star_finding``, printed by ``run --verbose``
  only; the others ``ivs-drake run`` prints as ``warning:`` lines).
- ``reconstruction``: {chosen_by, rms_reprojection_px} of the scaled Euclidean
  reconstruction the plan started from (null when it failed): ``chosen_by`` says what chose
  the decomposition of the homography (``core.planar_choice.CHOSEN_BY``: "unique",
  "off-plane marks"; for a planar target "images", "arm", "normal prior", "either";
  "at rest" when the two images already agreed).

``run`` (with 0 frames when the loop never started, e.g. the plan failed or the arm
cannot reach it: then every quantity of the log is null, and ``hidden_mark_frames`` {}):

- ``status``, ``message``: the supervisor's outcome (one of ``statuses``).
- ``frames``: number of video frames logged (len of the log's t_s).
- ``final_error_px``: RMS over the marks of |s_j - s*_j| in the last frame, s* the
  desired image (``RunResult.s_goal``); ``final_error_max_px``: the largest of these
  |s_j - s*_j|. Marks not found in that frame (NaN features) are left out (null when none
  was found); ``final_marks_found``: how many were found. ``final_error_px`` is
  ``RunResult.final_error_px`` (one definition).
- ``final_translation_error_m``: |p_TC - p_TD| at the last frame, the camera's distance
  to the TRUE desired pose (the nominal camera frame C, the one the robot moves, against
  the scenario's X_TD); ``final_rotation_error_deg``: the angle of R_TD^T R_TC there.
  Ground truth the method never sees: a run whose image error converged while its pose is
  off (a wrong correspondence, a symmetric target) shows here.
- ``max_tracking_error_px``: largest |s_j(t) - s*_j(t)| of any found mark at any frame,
  s*(t) the planned trajectory the controller tracked (the paper's Fig. 7e); null when it
  tracked none (classic IBVS and PBVS regulate to s*: their s - s* is no tracking error).
  ``RunResult.max_tracking_error_px`` (one definition).
- ``min_border_margin_px``: smallest distance of any mark's true projected centre to the
  image border over the run (negative outside; a rendered disk touches the border, and is
  lost, about one disk radius earlier).
- ``min_occlusion_distance_px``: smallest true image distance of a guarded mark to its
  part over the run (null without guarded pairs).
- ``frames_all_marks_visible``: frames where every mark is found, none is hidden (ground
  truth) and every true projection is inside the image.
- ``hidden_mark_frames``: mark id (str) -> number of frames it was hidden (ground truth:
  ray casting, or the label image in rendered runs with truth.label_image); only marks
  hidden at least once.
- ``camera_path_length_m``: sum over frames of |p_TC(k+1) - p_TC(k)| (camera centre in
  the target frame); ``straight_line_length_m``: |p_TD - p_TC_initial| from the scenario.
- ``sim_time_s``: simulated time of the last frame; ``wall_time_s``: wall time of the
  whole run (set-up, planning, loop); ``real_time_factor``: sim_time_s / wall_time_s;
  ``loop_time_s``: wall time of the video-rate loop alone; ``loop_real_time_factor``:
  sim_time_s / loop_time_s.
- ``max_joint_speed_rad_s``: largest |qdot_i| of any joint at any frame;
  ``min_joint_limit_margin_rad``: smallest distance of any joint to its nearer limit
  (``RunResult.joint_limits_rad``) at any frame. Both null for runs without an arm.
- ``min_clearance_m``: the arm's smallest signed distance (links, camera body) to any other
  collision shape (its own unfiltered links, the target's plates) at any frame, m (<= 0:
  touching or overlapping; the run ends ``collision`` below robot.collision_clearance_m);
  ``min_clearance_pair``: [the arm's body, the other geometry] of that frame, e.g.
  ["camera_link", "target/P2_plate"]. Both null without an arm, or when nothing came
  within ``drake.systems.clearance_monitor.CLEARANCE_RANGE_M`` (0.1 m) of the arm.
- ``max_camera_acceleration_m_s2``, ``max_camera_acceleration_deg_s2``: the largest change
  of the commanded twist T_c = [v; w] between two consecutive frames over the video period
  T, |v(k+1) - v(k)| / T (m/s^2) and |w(k+1) - w(k)| / T (deg/s^2), the camera at rest
  before the first frame (so the start counts); ``max_velocity_jump_m_s``,
  ``max_velocity_jump_deg_s``: those largest changes themselves, |v(k+1) - v(k)| (m/s)
  and |w(k+1) - w(k)| (deg/s); ``max_velocity_jump_t_s``: the time of the frame whose
  command makes the largest linear change (0: the start). A smooth motion has no jump at
  the start or at the end of the planned trajectory (docs/method.md sec. 6).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..core.plan import PLAN_STATUSES
from ..core.rotation import thetau_from_rotation
from ..scenario import Scenario
from ..scenario.choices import RECORD_MODES, check_option
from ..servo.plan_truth import hidden_along_plan
from ..servo.records import RunResult
from ..servo.supervisor import RUN_STATUSES

PLAN_FIELDS = ("status", "message", "iterations", "time_s", "min_border_margin_px",
               "min_occlusion_distance_px", "min_occlusion_distance_per_pair_px",
               "hidden_marks", "stage", "stage_one", "global", "guarded_pairs",
               "constraint_margins", "constraint_extremes", "violation", "violations",
               "warnings", "reconstruction")


def run_metrics(run: RunResult, scenario: Scenario, *, mode: str, potentials: str | None,
                controller: str) -> dict:
    """The figures of merit of ``run`` (see the module docstring for every field)."""
    if not isinstance(run, RunResult):
        raise TypeError(f"run must be a RunResult, got {type(run).__name__}")
    check_option("mode", mode, RECORD_MODES)
    return {
        "scenario": scenario.name,
        "mode": mode,
        "potentials": potentials,
        "controller": controller,
        "occlusion_truth": "label_image" if len(run.log["visible_fraction"]) else "ray_cast",
        "statuses": list(RUN_STATUSES),
        "plan_statuses": list(PLAN_STATUSES),
        "plan": plan_metrics(run, scenario),
        "run": loop_metrics(run, scenario),
    }


def plan_metrics(run: RunResult, scenario: Scenario) -> dict:
    """The ``plan`` section: the planner's outcome and its ground-truth judgement."""
    if run.task is None:
        return dict.fromkeys(PLAN_FIELDS)
    plan = run.task.plan
    hidden = (hidden_along_plan(scenario, plan.Y) if len(plan.Y)
              else np.zeros((0, len(scenario.mark_ids())), dtype=bool))
    ids = scenario.mark_ids()
    return {
        "status": plan.status,
        "message": plan.message,
        "iterations": int(plan.iterations),
        "time_s": _float(plan.time_s),
        "min_border_margin_px": _min(plan.border_margin_px),
        "min_occlusion_distance_px": _min(plan.occlusion_distance_px),
        "min_occlusion_distance_per_pair_px": _per_pair_min(
            plan.occlusion_distance_px, scenario.guarded_pair_names(plan.guarded_pairs)),
        "hidden_marks": [int(ids[j]) for j in np.flatnonzero(np.any(hidden, axis=0))],
        "stage": plan.stage,
        "stage_one": _json_dict(plan.stage_one),
        "global": _json_dict(plan.global_stage),
        "guarded_pairs": [f"{m}:{p}" for m, p in scenario.guarded_pair_names(plan.guarded_pairs)],
        **_check_metrics(plan.check),
        "warnings": list(plan.warnings),
        "reconstruction": _reconstruction_metrics(run.task.recon),
    }


def _reconstruction_metrics(recon) -> dict | None:
    """The ``plan.reconstruction`` field: how the reconstruction was chosen and how well it
    fits both images (null when it failed)."""
    if recon is None:
        return None
    return {"chosen_by": recon.chosen_by,
            "rms_reprojection_px": _float(recon.rms_reprojection_px)}


def _check_metrics(check) -> dict:
    """The constraint fields of the plan section from a PathCheck (None: not checked)."""
    if check is None:
        return {"constraint_margins": None, "constraint_extremes": None, "violation": None,
                "violations": None}
    angle = {"facing"}
    convert = (lambda name, v: None if v is None else
               float(np.degrees(v)) if name in angle else float(v))
    return {"constraint_margins": {k: convert(k, v) for k, v in check.margins.items()},
            "constraint_extremes": {k: convert(k, v) for k, v in check.smallest.items()},
            "violation": check.violation, "violations": dict(check.violations or {})}


def _json_dict(d: dict | None) -> dict | None:
    """A dict of floats, ints, strings and bools as JSON-ready values (NaN/inf -> null)."""
    if d is None:
        return None
    return {k: (v if isinstance(v, (str, bool)) or v is None else
                int(v) if isinstance(v, (int, np.integer)) else _float(v)) for k, v in d.items()}



def loop_metrics(run: RunResult, scenario: Scenario) -> dict:
    """The ``run`` section: outcome and quantities of the logged video frames."""
    log = run.log
    t_s, s = (np.asarray(log[k], dtype=float) for k in ("t_s", "s"))
    frames = len(t_s)
    straight = float(np.linalg.norm(scenario.X_TD()[:3, 3] - scenario.X_TC_initial()[:3, 3]))
    out = {
        "status": run.status, "message": run.message, "frames": frames,
        "straight_line_length_m": straight,
        "wall_time_s": _float(run.wall_time_s), "loop_time_s": _float(run.loop_time_s),
        "hidden_mark_frames": {},
    }
    empty = ("final_error_px", "final_error_max_px", "final_marks_found",
             "final_translation_error_m", "final_rotation_error_deg",
             "max_tracking_error_px", "min_border_margin_px", "min_occlusion_distance_px",
             "frames_all_marks_visible", "camera_path_length_m", "sim_time_s",
             "real_time_factor", "loop_real_time_factor", "max_joint_speed_rad_s",
             "min_joint_limit_margin_rad", "min_clearance_m", "min_clearance_pair",
             *ACCELERATION_FIELDS)
    out.update(dict.fromkeys(empty))
    if frames == 0:
        return out
    out["final_marks_found"] = run.final_marks_found
    if run.s_goal is not None:
        out["final_error_px"] = _float(run.final_error_px)
        out["final_error_max_px"] = _max(np.linalg.norm(s[-1] - run.s_goal, axis=1))
    out.update(final_pose_errors(log, scenario.X_TD()))
    out["max_tracking_error_px"] = _float(run.max_tracking_error_px)
    margin = np.asarray(log["border_margin_px"], dtype=float)
    out["min_border_margin_px"] = _min(margin)
    out["min_occlusion_distance_px"] = _min(log["occlusion_distance_px"])
    hidden = np.asarray(log["hidden"], dtype=bool).reshape(frames, -1)
    found = np.all(np.isfinite(s), axis=(1, 2))
    out["frames_all_marks_visible"] = int(np.sum(found & ~hidden.any(axis=1) & (margin >= 0)))
    ids = scenario.mark_ids()
    out["hidden_mark_frames"] = {str(ids[j]): int(c) for j, c in enumerate(hidden.sum(axis=0))
                                 if c > 0}
    p_TC = np.asarray(log["p_TC"], dtype=float)
    out["camera_path_length_m"] = float(np.linalg.norm(np.diff(p_TC, axis=0), axis=1).sum())
    sim = float(t_s[-1])
    out["sim_time_s"] = sim
    out["real_time_factor"] = _ratio(sim, run.wall_time_s)
    out["loop_real_time_factor"] = _ratio(sim, run.loop_time_s)
    out.update(_joint_metrics(log, run.joint_limits_rad))
    out.update(_clearance_metrics(log))
    out.update(camera_acceleration_metrics(log["T_c"], t_s, scenario.camera.period_s))
    return out


def final_pose_errors(log, X_TD) -> dict:
    """``final_translation_error_m`` and ``final_rotation_error_deg`` of the last logged
    camera pose (log p_TC, R_TC) against the desired pose X_TD (4, 4); null without a
    frame (or a log without rotations)."""
    p_TC, R_TC = np.asarray(log["p_TC"], dtype=float), np.asarray(log.get("R_TC", []),
                                                                   dtype=float)
    if not len(p_TC) or len(R_TC) != len(p_TC):
        return {"final_translation_error_m": None, "final_rotation_error_deg": None}
    angle = np.linalg.norm(thetau_from_rotation(X_TD[:3, :3].T @ R_TC[-1]))
    return {"final_translation_error_m": _float(np.linalg.norm(p_TC[-1] - X_TD[:3, 3])),
            "final_rotation_error_deg": _float(np.degrees(angle))}


ACCELERATION_FIELDS = ("max_camera_acceleration_m_s2", "max_camera_acceleration_deg_s2",
                       "max_velocity_jump_m_s", "max_velocity_jump_deg_s",
                       "max_velocity_jump_t_s")


def camera_acceleration_metrics(T_c, t_s, period_s: float) -> dict:
    """The acceleration fields of the ``run`` section from the commanded twists T_c (F, 6)
    at the frame times t_s (F,), held over period_s each, from rest (all null without a
    frame or when a twist is not finite)."""
    T_c = np.asarray(T_c, dtype=float).reshape(-1, 6)
    if not len(T_c) or not np.all(np.isfinite(T_c)) or not period_s > 0:
        return dict.fromkeys(ACCELERATION_FIELDS)
    change = np.diff(np.vstack([np.zeros(6), T_c]), axis=0)
    jump_v = np.linalg.norm(change[:, :3], axis=1)
    jump_w = np.degrees(np.linalg.norm(change[:, 3:], axis=1))
    k = int(np.argmax(jump_v))
    return {"max_camera_acceleration_m_s2": float(jump_v.max() / period_s),
            "max_camera_acceleration_deg_s2": float(jump_w.max() / period_s),
            "max_velocity_jump_m_s": float(jump_v.max()),
            "max_velocity_jump_deg_s": float(jump_w.max()),
            "max_velocity_jump_t_s": float(np.asarray(t_s, dtype=float)[k])}


def write_metrics(metrics: dict, path) -> Path:
    """Write ``metrics`` as JSON (indent 2, sorted keys; NaN refused) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(metrics, indent=2, sort_keys=True, allow_nan=False) + "\n")
    return path


def _joint_metrics(log, joint_limits_rad) -> dict:
    q, qdot = np.asarray(log["q"], dtype=float), np.asarray(log["qdot"], dtype=float)
    out = {"max_joint_speed_rad_s": _max(np.abs(qdot)) if qdot.size else None}
    if q.size and joint_limits_rad is not None:
        q_min, q_max = (np.asarray(limit, dtype=float) for limit in joint_limits_rad)
        out["min_joint_limit_margin_rad"] = _min(np.minimum(q - q_min, q_max - q))
    return out


def _clearance_metrics(log) -> dict:
    """``min_clearance_m`` and ``min_clearance_pair`` from the log's clearance_m (F,) and
    clearance_pair (F, 2) (both null when no frame had a pair within range)."""
    distance = np.asarray(log.get("clearance_m", []), dtype=float)
    if not np.isfinite(distance).any():
        return {"min_clearance_m": None, "min_clearance_pair": None}
    k = int(np.argmin(distance))  # +inf: no pair within range
    return {"min_clearance_m": float(distance[k]),
            "min_clearance_pair": [str(name) for name in log["clearance_pair"][k]]}


def _per_pair_min(distances, pairs) -> dict:
    d = np.asarray(distances, dtype=float)
    if d.ndim != 2 or d.shape[1] != len(pairs):
        return {}
    return {f"{mark}:{part}": _min(d[:, k]) for k, (mark, part) in enumerate(pairs)}


def _float(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _min(x) -> float | None:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.min()) if x.size else None


def _max(x) -> float | None:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else None


def _ratio(a: float, b: float) -> float | None:
    return _float(a / b) if b > 0 else None
