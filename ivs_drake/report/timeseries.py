"""The record of a run as data files: every logged signal at every frame, and what the
figures draw besides.

A run's results folder holds (docs/timeseries.md documents every column):

- ``timeseries.csv``: one row per video frame, one column per signal, the unit in its name
  (``t_s``, ``u_px_M7``, ``v_star_px_M7``, ``vx_mps``, ``q1_rad``, ...); numbers written
  so that they read back exactly (NaN: ``nan``);
- ``timeseries.npz``: the same columns as 1-D numpy arrays under the same names;
- ``run_data.npz``: what is not per frame: the desired image s*, the plan along its steps,
  the rendered first, last and desired images, the camera's intrinsics, the marks, the
  poses X_TD and X_WT, the joint limits, and ``info_json`` (the run's labels: scenario,
  controller, status, the plan's stage, the image size, the mark ids and parts...).

:func:`run_series` builds a :class:`RunSeries` from a run (either loop, either mode),
:func:`write_series` writes it and :func:`read_series` reads it back, exactly: the figures
(:mod:`.figures`) are drawn from a RunSeries, so ``ivs-drake run`` and ``ivs-drake plot``
draw the same figures from the same data.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.interaction import interaction_matrix_pixels_unchecked
from ..core.laws import law_spec
from ..core.pose import planned_camera_poses
from ..core.rotation import thetau_from_rotation
from ..scenario import Scenario
from ..scenario.choices import RECORD_MODES, check_option
from ..servo.records import RunResult
from ..servo.supervisor import rms_error_px

CSV_NAME, NPZ_NAME, RUN_DATA_NAME = "timeseries.csv", "timeseries.npz", "run_data.npz"
#: What ``run_data.npz``'s ``info_json`` says it is, and the layout's version.
FORMAT, VERSION = "ivs_drake run series", 1
#: The camera twist T_c = [v; w] in C (m/s, rad/s).
TWIST = ("vx_mps", "vy_mps", "vz_mps", "wx_radps", "wy_radps", "wz_radps")
JOINTS = tuple(f"q{i}_rad" for i in range(1, 7))
JOINT_SPEEDS = tuple(f"qdot{i}_radps" for i in range(1, 7))
#: (u, v) column templates of the image points, {} the mark's id.
FEATURES, REFERENCE = ("u_px_M{}", "v_px_M{}"), ("u_star_px_M{}", "v_star_px_M{}")
REFERENCE_RATE = ("du_star_pxps_M{}", "dv_star_pxps_M{}")
STATUS_RUNNING = "running"


class SeriesError(ValueError):
    """A folder without a readable time series; the message names the folder and why."""


def pose_columns(frame: str) -> tuple[str, ...]:
    """The 6 columns of the camera pose X_<frame> (frame "TC", "DC" or "WC"): position (m)
    and theta*u of the rotation (rad)."""
    return tuple(f"{axis}_{frame}_m" for axis in "xyz") + tuple(
        f"thetau{axis}_{frame}_rad" for axis in "xyz")


def pair_column(mark_id: int, part: str) -> str:
    """The column of a guarded pair's true image distance, e.g. occlusion_distance_px_M7_P1."""
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(part))
    return f"occlusion_distance_px_M{mark_id}_{safe}"


@dataclass(frozen=True)
class RunSeries:
    """A run's time series: ``columns`` (name -> (F,) array, the CSV's columns in order),
    ``arrays`` (run_data.npz's arrays) and ``info`` (its labels, a JSON dict)."""

    columns: dict
    arrays: dict
    info: dict

    @property
    def frames(self) -> int:
        return len(self.columns["t_s"])

    @property
    def mark_ids(self) -> list[int]:
        return list(self.info["mark_ids"])

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t_s"]

    def per_mark(self, template: str) -> np.ndarray:
        """(F, n): the column ``template.format(id)`` of every mark, e.g. "hidden_M{}"."""
        return np.stack([self.columns[template.format(i)] for i in self.mark_ids], axis=1
                        ).reshape(self.frames, len(self.mark_ids))

    def points(self, templates=FEATURES) -> np.ndarray:
        """(F, n, 2) image points from a (u, v) pair of templates (default: the features s;
        :data:`REFERENCE`: s*(t))."""
        return np.stack([self.per_mark(t) for t in templates], axis=2)

    def stack(self, names) -> np.ndarray | None:
        """(F, len(names)) of the columns ``names``; None when the run has none of them."""
        if not all(name in self.columns for name in names):
            return None
        return np.stack([self.columns[name] for name in names], axis=1).reshape(
            self.frames, len(names))

    @property
    def has_frames(self) -> bool:
        return self.frames > 0

    @property
    def has_plan(self) -> bool:
        """The run has a planned path (at least two configurations) to draw."""
        return len(self.arrays.get("plan_s_px", ())) >= 2

    @property
    def s_goal(self) -> np.ndarray | None:
        return self.arrays.get("s_goal_px")

    def pairs(self, which: str = "run") -> list[tuple[int, str]]:
        """Guarded pairs (mark id, part): "run", those of the run's columns (the ground
        truth's); "plan", those of the plan's distances."""
        pairs = self.info["guarded_pairs"] if which == "run" else \
            (self.info["plan"] or {}).get("guarded_pairs", [])
        return [(int(mark), str(part)) for mark, part in pairs]

    def plan_distance(self, mark_id: int, part: str) -> np.ndarray:
        """(N,) the pair's image distance along the plan (px)."""
        k = self.pairs("plan").index((mark_id, part))
        return self.arrays["plan_occlusion_distance_px"][:, k]


def run_series(run: RunResult, scenario: Scenario, *, mode: str | None = None,
               potentials: str | None = None) -> RunSeries:
    """The :class:`RunSeries` of a run of either loop (``run_ideal`` or ``run_drake``) of
    ``scenario``; ``mode`` and ``potentials``: the labels of how it ran (as metrics.json's:
    ``scenario.choices.RECORD_MODES``)."""
    if not isinstance(run, RunResult):
        raise TypeError(f"run must be a RunResult, got {type(run).__name__}")
    check_option("mode", mode, (None, *RECORD_MODES))
    return RunSeries(frame_columns(run, scenario), _run_arrays(run, scenario),
                     _info(run, scenario, mode, potentials))


def frame_columns(run: RunResult, scenario: Scenario) -> dict:
    """name -> (F,) array of every column of timeseries.csv (docs/timeseries.md)."""
    log, ids = run.log, scenario.mark_ids()
    F, n = len(log["t_s"]), len(ids)
    columns = {"frame": np.arange(F, dtype=np.int64),
               "t_s": np.asarray(log["t_s"], dtype=float).reshape(F)}

    def add(template, values, dtype=float):
        values = np.asarray(values, dtype=dtype).reshape(F, n)
        for j, mark_id in enumerate(ids):
            columns[template.format(mark_id)] = values[:, j].copy()

    def add_points(templates, values):
        values = np.asarray(values, dtype=float).reshape(F, n, 2)
        for j, mark_id in enumerate(ids):
            for k, template in enumerate(templates):
                columns[template.format(mark_id)] = values[:, j, k].copy()

    s = np.asarray(log["s"], dtype=float).reshape(F, n, 2)
    s_star = np.asarray(log["s_star"], dtype=float).reshape(F, n, 2)
    add_points(FEATURES, s)
    add_points(REFERENCE, s_star)
    add_points(REFERENCE_RATE, log["s_star_dot"])
    add("rho_star_M{}", log["rho_star"])
    add("found_M{}", np.all(np.isfinite(s), axis=2), bool)
    add("hidden_M{}", log["hidden"], bool)
    if len(log["visible_fraction"]):
        add("visible_fraction_M{}", log["visible_fraction"])
    add("margin_px_M{}", log["margin_px"])
    add("Z_m_M{}", log["depth_m"])
    goal = np.full((n, 2), np.nan) if run.s_goal is None else np.asarray(run.s_goal, float)
    add("error_px_M{}", np.linalg.norm(s - goal, axis=2))
    add("tracking_error_px_M{}", np.linalg.norm(s - s_star, axis=2))
    columns["error_rms_px"] = np.array([rms_error_px(frame, goal) for frame in s]).reshape(F)
    for name, values in zip(TWIST, np.asarray(log["T_c"], dtype=float).reshape(F, 6).T):
        columns[name] = values.copy()
    for frame, (p, thetau) in _poses(log, scenario, F).items():
        columns.update(zip(pose_columns(frame), np.hstack([p, thetau]).T.copy()))
    if len(log["q"]):
        for names, key in ((JOINTS, "q"), (JOINT_SPEEDS, "qdot")):
            columns.update(zip(names, np.asarray(log[key], dtype=float).reshape(F, 6).T.copy()))
    if len(log.get("clearance_m", [])):
        columns["clearance_m"] = np.asarray(log["clearance_m"], dtype=float).reshape(F)
        columns["clearance_pair"] = np.array([" to ".join(pair) if pair[0] else ""
                                              for pair in log["clearance_pair"]], dtype=str)
    columns["border_margin_px"] = np.asarray(log["border_margin_px"], dtype=float).reshape(F)
    columns["view_angle_deg"] = np.asarray(log["view_angle_deg"], dtype=float).reshape(F)
    pairs = scenario.guarded_pair_names()
    distances = np.asarray(log["occlusion_distance_px"], dtype=float).reshape(F, len(pairs))
    for k, (mark_id, part) in enumerate(pairs):
        columns[pair_column(mark_id, part)] = distances[:, k].copy()
    K = scenario.camera.intrinsics().K
    columns["cond_L"] = condition_numbers(s, np.asarray(log["depth_m"], float).reshape(F, n), K)
    columns["cond_L_star"] = (
        condition_numbers(s_star, np.asarray(log["rho_star"], float).reshape(F, n)
                          * scenario.d_star_estimate_m, K)
        if law_spec(run.controller).tracks_plan else np.full(F, np.nan))
    columns["status"] = np.array([STATUS_RUNNING] * (F - 1) + [run.status] * (F > 0),
                                 dtype=str).reshape(F)
    return columns


def condition_numbers(uv, Z, K) -> np.ndarray:
    """(F,) the condition number sigma_max / sigma_min of the pixel interaction matrix
    L_p(uv_k, Z_k) (2n, 6) (eq. 20) of each frame: uv (F, n, 2) pixels, Z (F, n) depths (m),
    K (3, 3) intrinsics. NaN for a frame with a point not finite or a depth <= 0; inf when
    L_p has rank < 6."""
    uv, Z = np.asarray(uv, dtype=float), np.asarray(Z, dtype=float)
    F, n = Z.shape
    out = np.full(F, np.nan)
    valid = np.all(np.isfinite(uv), axis=(1, 2)) & np.all(np.isfinite(Z) & (Z > 0), axis=1)
    if valid.any():
        L = interaction_matrix_pixels_unchecked(uv[valid].reshape(-1, 2), Z[valid].ravel(), K)
        sigma = np.linalg.svd(L.reshape(-1, 2 * n, 6), compute_uv=False)
        with np.errstate(divide="ignore"):
            out[valid] = sigma[:, 0] / sigma[:, -1]
    return out


def _poses(log, scenario: Scenario, F: int) -> dict:
    """frame -> (p (F, 3), theta*u (F, 3)) of the camera pose: "TC" (the logged nominal
    camera frame C in the target frame T), "DC" (C in the TRUE desired frame D) and "WC"
    (C in the world W, for a scenario with a robot section)."""
    p_TC = np.asarray(log["p_TC"], dtype=float).reshape(F, 3)
    R_TC = np.asarray(log["R_TC"], dtype=float).reshape(F, 3, 3)
    X_TD = scenario.X_TD()
    frames = {"TC": (p_TC, R_TC),
              "DC": ((p_TC - X_TD[:3, 3]) @ X_TD[:3, :3], X_TD[:3, :3].T @ R_TC)}
    if scenario.robot is not None:
        X_WT = scenario.robot.X_WT.X()
        frames["WC"] = (p_TC @ X_WT[:3, :3].T + X_WT[:3, 3], X_WT[:3, :3] @ R_TC)
    return {frame: (p, np.array([thetau_from_rotation(R_k) for R_k in R]).reshape(F, 3))
            for frame, (p, R) in frames.items()}


def _run_arrays(run: RunResult, scenario: Scenario) -> dict:
    """run_data.npz's arrays (docs/timeseries.md)."""
    arrays = {"K": scenario.camera.intrinsics().K, "X_TD": scenario.X_TD(),
              "p_TM_m": scenario.p_TM()}
    if scenario.robot is not None:
        arrays["X_WT"] = scenario.robot.X_WT.X()
    if run.s_goal is not None:
        arrays["s_goal_px"] = np.asarray(run.s_goal, dtype=float)
    if run.joint_limits_rad is not None:
        arrays["joint_limits_rad"] = np.asarray(run.joint_limits_rad, dtype=float)
    if run.task is not None and len(run.task.plan.Y):
        plan = run.task.plan
        arrays["plan_Y"] = np.asarray(plan.Y, dtype=float)
        arrays["plan_s_px"] = np.asarray(plan.s, dtype=float)
        arrays["plan_occlusion_distance_px"] = np.asarray(
            plan.occlusion_distance_px, dtype=float).reshape(len(plan.Y), -1)
        arrays["plan_p_TC_m"] = planned_camera_poses(
            scenario.X_TD(), plan.Y, scenario.d_star_estimate_m)[:, :3, 3]
    for which, image in (run.images or {}).items():
        arrays[f"image_{which}"] = np.asarray(image, dtype=np.uint8)
    return {name: np.asarray(value) for name, value in arrays.items()}


def _info(run: RunResult, scenario: Scenario, mode, potentials) -> dict:
    """run_data.npz's ``info_json`` (docs/timeseries.md)."""
    parts = scenario.part_names()
    spec = law_spec(run.controller)
    plan = None
    if run.task is not None:
        p = run.task.plan
        plan = {"status": p.status, "message": p.message, "stage": p.stage,
                "stage_one_status": (p.stage_one or {}).get("status"),
                "guarded_pairs": [[int(m), str(part)] for m, part in
                                  scenario.guarded_pair_names(p.guarded_pairs)]}
    robot = scenario.robot
    return {
        "format": FORMAT, "version": VERSION, "scenario": scenario.name, "mode": mode,
        "potentials": potentials, "controller": run.controller, "law_caption": spec.caption,
        "tracks_plan": spec.tracks_plan, "status": run.status, "message": run.message,
        "period_s": scenario.camera.period_s, "width_px": scenario.camera.width_px,
        "height_px": scenario.camera.height_px, "mark_ids": [int(i) for i in scenario.mark_ids()],
        "mark_parts": [parts[k] for k in scenario.mark_part_index()], "part_names": parts,
        "guarded_pairs": [[int(m), str(part)] for m, part in scenario.guarded_pair_names()],
        "xi_px": scenario.planner.xi_px, "d_star_estimate_m": scenario.d_star_estimate_m,
        "joint_limit_margin_rad": None if robot is None else robot.joint_limit_margin_rad,
        "planning_clearance_m": scenario.workcell.planning_clearance_m,
        "plan": plan,
    }


def write_series(series: RunSeries, folder) -> list[Path]:
    """Write timeseries.csv, timeseries.npz and run_data.npz into ``folder`` (created);
    returns their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / CSV_NAME, folder / NPZ_NAME, folder / RUN_DATA_NAME]
    with open(paths[0], "w", newline="") as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(series.columns)
        text = [_csv_text(values) for values in series.columns.values()]
        writer.writerows(zip(*text))
    np.savez_compressed(paths[1], **series.columns)
    np.savez_compressed(paths[2], **series.arrays,
                        info_json=np.array(json.dumps(series.info, allow_nan=False)))
    return paths


def _csv_text(values: np.ndarray) -> list[str]:
    """A column as text that reads back exactly: shortest round-trip floats (nan, inf,
    -inf), ints, 0/1 for flags, strings as they are."""
    if values.dtype == bool:
        return ["1" if v else "0" for v in values]
    if values.dtype.kind in "iu":
        return [str(int(v)) for v in values]
    if values.dtype.kind == "f":
        return [repr(float(v)) for v in values]
    return [str(v) for v in values]


def check_run_folder(folder, marker: str | None = "metrics.json") -> Path:
    """``folder`` as a Path when it is the results folder of an ``ivs-drake run`` (its
    ``marker``, None: not asked for) holding a time series; SeriesError naming the folder
    and what it lacks otherwise."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SeriesError(f"{folder}: not a folder")
    if marker is not None and not (folder / marker).is_file():
        raise SeriesError(f"{folder}: not the results folder of an ivs-drake run (no "
                          f"{marker})")
    for name in (NPZ_NAME, RUN_DATA_NAME):
        if not (folder / name).is_file():
            raise SeriesError(f"{folder}: no {name} (not the results folder of an ivs-drake "
                              "run that wrote its time series)")
    return folder


def read_run_folder(folder) -> RunSeries:
    """The RunSeries of an ``ivs-drake run`` results folder (its metrics.json and its
    time series); SeriesError naming the folder when it is not one."""
    return read_series(check_run_folder(folder))


def read_series(folder) -> RunSeries:
    """The RunSeries a run wrote into ``folder`` (:func:`write_series`); SeriesError naming
    the folder when it holds none or one that cannot be read."""
    folder = check_run_folder(folder, marker=None)
    try:
        with np.load(folder / NPZ_NAME, allow_pickle=False) as data:
            columns = {name: data[name] for name in data.files}
        with np.load(folder / RUN_DATA_NAME, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files if name != "info_json"}
            info = json.loads(str(data["info_json"]))
    except (OSError, ValueError, KeyError) as error:
        why = " ".join(str(error).split())
        raise SeriesError(f"{folder}: cannot read its time series ({why})") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise SeriesError(f"{folder}: {RUN_DATA_NAME} is not an ivs_drake run series")
    if info.get("version") != VERSION:
        raise SeriesError(f"{folder}: time series version {info.get('version')}, this "
                          f"ivs_drake reads version {VERSION}")
    lengths = {len(values) for values in columns.values()}
    if "t_s" not in columns or len(lengths) != 1:
        raise SeriesError(f"{folder}: {NPZ_NAME}: its columns are not one table")
    return RunSeries(columns, arrays, info)

