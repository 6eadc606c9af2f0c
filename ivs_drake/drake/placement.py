"""Where to put the UR5e so that a scenario's camera path is comfortably reachable.

The camera path of a scenario (docs/method.md sec. 5, joint space) is X_TC_k = X_TD X_DC_k, in
the target frame T. With the target at X_WT and the arm's base at X_WBase, the arm must
reach X_BC_k = X_WBase^-1 X_WT X_TC_k. :func:`check_reachability` grades one placement
(joint path found, joint-limit margin, smallest singular value of J_C, elbow up, the camera
away from the arm and the arm out of the camera's view of the marks); :func:`place_base`
grades a grid of base positions and yaws and returns the best one.

The arm is a skeleton of segments between its joint origins (base, shoulder, elbow, wrist 1,
wrist 2, wrist 3, camera); "elbow up" means the elbow lies above the shoulder-to-wrist line.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from ..core.pose import invert_pose, planned_camera_poses, transform_points
from ..servo.planning import plan_task
from .arm import ArmKinematics
from .joint_path import _joint_paths, _path_arguments

#: Bodies whose frame origins form the arm skeleton, base to camera.
SKELETON = ("base_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
            "wrist_3_link", "camera_link")
#: Skeleton segments (index pairs) the camera and its sight lines must keep clear of:
#: the base column, the upper arm and the forearm (the wrist carries the camera).
ARM_SEGMENTS = ((0, 1), (1, 2), (2, 3))


def scenario_camera_path_T(scenario, potentials: str = "both") -> np.ndarray:
    """The planned camera poses X_TC_k (N, 4, 4) of a scenario, initial to desired.

    Plans from the scenario's exact images (a planar target's reconstruction chosen by the
    true displacement X_DC, as the arm would measure it) and places the plan with the true
    d* (core.pose.planned_camera_poses). Raises ValueError when the plan fails.
    """
    task = plan_task(scenario, scenario.desired_image(), scenario.initial_image(), potentials,
                     X_DC_prior=scenario.X_DC_initial())
    if not task.plan.ok:
        raise ValueError(f"scenario {scenario.name}: the plan failed ({task.plan.status})")
    return planned_camera_poses(scenario.X_TD(), task.plan.Y, scenario.d_star_m())


def _segment_distance(p0, p1, q0, q1) -> float:
    """Smallest distance between the segments [p0, p1] and [q0, q1] (3D)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    c, b = d1 @ r, d1 @ d2
    denom = a * e - b * b
    s = np.clip((b * f - c * e) / denom, 0.0, 1.0) if denom > 1e-12 * a * e else 0.0
    t = (b * s + f) / e if e > 0 else 0.0
    if t < 0.0 or t > 1.0:
        t = float(np.clip(t, 0.0, 1.0))
        s = float(np.clip((t * b - c) / a, 0.0, 1.0)) if a > 0 else 0.0
    return float(np.linalg.norm(p0 + s * d1 - q0 - t * d2))


def elbow_height(points) -> float:
    """Signed height (m, along +z of the points' frame) of the elbow above the line from the
    shoulder to wrist 1; > 0 is elbow up. points: the skeleton (len(SKELETON), 3)."""
    shoulder, elbow, wrist = points[1], points[2], points[3]
    axis = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    off = (elbow - shoulder) - ((elbow - shoulder) @ axis) * axis
    up = np.array([0.0, 0.0, 1.0]) - axis[2] * axis
    return float(off @ up / max(np.linalg.norm(up), 1e-12))


def clearances(points, p_M) -> tuple[float, float]:
    """(camera clearance, sight clearance) in metres for one configuration.

    camera clearance: distance of the camera (points[-1]) to the ARM_SEGMENTS;
    sight clearance: distance of the segments camera -> mark (p_M (n, 3), same frame)
    to the ARM_SEGMENTS.
    """
    cam = points[-1]
    segments = [(points[i], points[j]) for i, j in ARM_SEGMENTS]
    cam_clear = min(_segment_distance(cam, cam, a, b) for a, b in segments)
    sight = min(_segment_distance(cam, m, a, b) for m in p_M for a, b in segments)
    return cam_clear, sight


@dataclass(frozen=True)
class Reachability:
    """Grade of one placement. Margins are minima over the path; ratios = the margins
    divided by their requirements, sorted ascending; score = ratios[0] (>= 1: every
    requirement met). Grades compare by ratios, lexicographically (rank)."""

    status: str
    message: str
    q_path: np.ndarray
    limit_margin_rad: float = np.nan
    sigma_min: float = np.nan
    elbow_height_m: float = np.nan
    camera_clearance_m: float = np.nan
    sight_clearance_m: float = np.nan
    score: float = -np.inf
    ratios: tuple = ()

    def rank(self) -> tuple:
        """Sort key: the sorted ratios rounded to 1e-6 (ties go to the next margin)."""
        return tuple(np.round(self.ratios, 6)) if self.ratios else (-np.inf,)


@dataclass(frozen=True)
class Requirements:
    """What a comfortable placement needs (see Reachability.score)."""

    limit_margin_rad: float = 0.3
    sigma_min: float = 0.05
    elbow_height_m: float = 0.05
    camera_clearance_m: float = 0.15
    sight_clearance_m: float = 0.08
    base_clearance_m: float = 0.15


def seed_configurations(azimuth_rad: float) -> np.ndarray:
    """IK seeds (16, 6) around the usual UR postures for a goal at base azimuth azimuth_rad:
    shoulder toward or away from it, lift and elbow signs, wrist flip."""
    q1 = (azimuth_rad + np.pi, azimuth_rad)
    grid = itertools.product(q1, (-2.2, -0.9), (1.5, -1.5), (-np.pi / 2,),
                             (np.pi / 2, -np.pi / 2), (0.0,))
    return np.array(list(grid))


def check_reachability(model: ArmKinematics, X_BC_path, p_BM, *, ik, max_joint_step_rad,
                       required: Requirements = Requirements()) -> Reachability:
    """Grade the camera path X_BC_path (N, 4, 4, base frame) for the best IK branch.

    The first pose is solved from every seed_configurations() seed; each distinct
    solution is followed along the path with joint_path (limit margin 0, the margins are
    measured instead) and graded; the best grade is returned. p_BM: marks (n, 3) in B.
    ik: dict of solve_ik options (tol_m, tol_rad, max_iters). model: the arm with its
    base at the identity (base frame B = world of its plant).
    """
    lo, hi = model.limits
    p0 = X_BC_path[0][:3, 3]
    starts = []
    for seed in seed_configurations(float(np.arctan2(p0[1], p0[0]))):
        q, ok, _ = model.ik(X_BC_path[0], seed, **ik)
        if ok and not any(np.abs(q - s).max() < 1e-3 for s in starts):
            starts.append(q)
    best = Reachability("unreachable", "initial pose not reached from any seed", np.empty((0, 6)))
    # Every start's path in lockstep (each as alone: joint_path.joint_paths).
    _, lo_, hi_, ik_, margin_, step_, follow = _path_arguments(
        model.plant, lo * 0.0, None, None, ik["tol_m"], ik["tol_rad"], ik["max_iters"], 0.0,
        max_joint_step_rad, 0.0, 0.0)
    X = np.repeat(np.asarray(X_BC_path, dtype=float)[None], len(starts), axis=0)
    paths = _joint_paths(model.plant, model.context, model.frame_C, X, np.array(starts), lo_,
                         hi_, ik_, margin_, step_, follow) if starts else []
    for q_path, status, message in paths:
        if status != "ok":
            if best.status != "ok" and not np.isfinite(best.score):
                best = Reachability(status, message, q_path)
            continue
        margin = float(np.minimum(q_path - lo, hi - q_path).min())
        sigma = min(np.linalg.svd(model.jacobian(q), compute_uv=False).min() for q in q_path)
        pts = [model.body_origins(q, SKELETON) for q in q_path]
        elbow = min(elbow_height(p) for p in pts)
        cam, sight = np.min([clearances(p, p_BM) for p in pts], axis=0)
        r = required
        ratios = tuple(sorted(float(x) for x in (
            margin / r.limit_margin_rad, sigma / r.sigma_min, elbow / r.elbow_height_m,
            cam / r.camera_clearance_m, sight / r.sight_clearance_m)))
        grade = Reachability("ok", message, q_path, margin, sigma, elbow, float(cam),
                             float(sight), ratios[0], ratios)
        if grade.rank() > best.rank():
            best = grade
    return best


def place_base(X_WT, poses_T, p_TM, target_points_T, *, base_x_m, base_y_m, base_z_m,
               base_yaw_rad, ik, max_joint_step_rad, required: Requirements = Requirements(),
               model=None):
    """Best base pose X_WBase (RigidTransform) on a grid, for camera poses poses_T (N, 4, 4)
    in the target frame T and marks p_TM (n, 3), with the target at X_WT (4, 4).

    The grid is the product of base_x_m, base_y_m, base_z_m (world position of base_link)
    and base_yaw_rad (rotation about world +z; the base stands upright on a pedestal). A cell
    whose vertical base axis passes within required.base_clearance_m (horizontally) of a
    point of target_points_T (m, 3: e.g. marks and plate vertices, in T) is skipped (status
    "base_collision"). Returns (X_WBase, Reachability of the best, list of
    (x, y, z, yaw, score, status, rank) per cell).
    """
    cells = itertools.product(base_x_m, base_y_m, base_z_m, base_yaw_rad)
    return grade_cells(X_WT, poses_T, p_TM, target_points_T, cells, ik=ik,
                       max_joint_step_rad=max_joint_step_rad, required=required, model=model)


def grade_cells(X_WT, poses_T, p_TM, target_points_T, cells, *, ik, max_joint_step_rad,
                required: Requirements = Requirements(), model=None):
    """:func:`place_base` over the base cells (x, y, z, yaw) given (world position of
    base_link in m, rotation about world +z in rad), in order (the first of equal grades
    wins). Returns what place_base does."""
    model = ArmKinematics() if model is None else model
    X_WT = np.asarray(X_WT, dtype=float)
    X_WC = X_WT @ np.asarray(poses_T, dtype=float)
    p_WM = transform_points(X_WT, np.asarray(p_TM, dtype=float))
    p_WP = transform_points(X_WT, np.asarray(target_points_T, dtype=float))
    best, best_X, table = None, None, []
    for x, y, z, yaw in cells:
        if np.hypot(p_WP[:, 0] - x, p_WP[:, 1] - y).min() < required.base_clearance_m:
            table.append((x, y, z, yaw, -np.inf, "base_collision", ()))
            continue
        X_WB = RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z]).GetAsMatrix4()
        X_BW = invert_pose(X_WB)
        p_BM = transform_points(X_BW, p_WM)
        grade = check_reachability(model, X_BW @ X_WC, p_BM, ik=ik,
                                   max_joint_step_rad=max_joint_step_rad, required=required)
        table.append((x, y, z, yaw, grade.score, grade.status, grade.rank()))
        if best is None or grade.rank() > best.rank():
            best, best_X = grade, RigidTransform(X_WB)
    return best_X, best, table
