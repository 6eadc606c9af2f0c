"""Phase b of the method (docs/method.md sec. 9): can the arm follow the planned camera path?

The plan lives in the image and in Y = [t; theta*u] with t = p_DC / d*, so the camera path
in the world needs d*, which the method knows only roughly (the scenario's
d_star_estimate_m). The path is placed at several d* scales (robot.d_star_uncertainty)
and mapped to joints (:func:`ivs_drake.drake.joint_path.joint_path`) before anything moves.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..core.pose import invert_pose, planned_camera_poses
from .analytic_ik import AnalyticIK
from .arm import ArmKinematics
from .camera_jacobian import camera_jacobian
from .joint_path import joint_paths
from .numeric_ik import IK_SIGMA_THRESHOLD

#: How a d*-range finding (:func:`is_d_star_finding`) begins.
D_STAR_FINDING = "the arm could not follow the plan were d*"


def ik_options(robot) -> dict:
    """The IK tolerances of a scenario's RobotConfig, as solve_ik's keyword arguments."""
    return {"tol_m": robot.ik_tol_m, "tol_rad": robot.ik_tol_rad,
            "max_iters": robot.ik_max_iters}


def path_options(robot) -> dict:
    """joint_path's keyword arguments from a RobotConfig: IK tolerances, the joint-limit
    margin, the largest joint step between poses, the follow tolerance."""
    return {**ik_options(robot), "limit_margin_rad": robot.joint_limit_margin_rad,
            "max_joint_step_rad": robot.max_joint_step_rad,
            "follow_tol_m": robot.follow_tol_m, "follow_tol_rad": robot.follow_tol_rad}


def planned_world_poses(Y, X_WC_initial, d_star_m: float) -> np.ndarray:
    """X_WC_k (N, 4, 4) of the planned configurations Y (N, 6) placed with the distance
    d_star_m: X_WD = X_WC_i X_DC_i^-1 with p_DC_i = d* t_i (phase b, docs/method.md sec. 9)."""
    X_DC = planned_camera_poses(np.eye(4), Y, d_star_m)
    X_WD = np.asarray(X_WC_initial) @ invert_pose(X_DC[0])
    return np.einsum("ij,kjl->kil", X_WD, X_DC)


def d_star_scales(low: float, high: float) -> list[float]:
    """The d* factors the joint-path check tries: 1 first, then low, high and their
    geometric means with 1 (a geometric grid over [low, high])."""
    return list(dict.fromkeys([1.0, low, high, float(np.sqrt(low)), float(np.sqrt(high))]))


def joint_path_verdict(kin: ArmKinematics, robot, d_star_est_m: float, Y, X_WC_initial,
                       q_initial):
    """Phase b under an uncertain d*: the planned path Y (N, 6) placed at every d* scale of
    robot.d_star_uncertainty (:func:`d_star_scales`) around d_star_est_m and mapped to
    joints from q_initial (6,), the camera starting at X_WC_initial (4, 4). The
    image-based tracking follows the path at the TRUE scale, which the method does not know.

    Returns None when the arm can follow it at every scale; ("ok", warning) when it can at
    the estimate but not at every scale (a d*-range finding, :func:`is_d_star_finding`); ("weak", warning) when it can at some scales but
    not at the estimate (the planner then looks for a better path first); (status, why) of
    the estimate's own check when it can at none. This is the ``accept`` test of
    :func:`ivs_drake.servo.planning.plan_task` in a Drake run. The scales' joint paths are
    solved together (:func:`~.joint_path.joint_paths`), each as alone.
    """
    factors = d_star_scales(*robot.d_star_uncertainty)
    X_WC = np.array([planned_world_poses(Y, X_WC_initial, f * d_star_est_m) for f in factors])
    paths = joint_paths(kin.plant, kin.context, kin.frame_C, X_WC, q_initial,
                        guesses=closed_form_guesses(kin, X_WC, q_initial),
                        **path_options(robot))
    results = {f: (status, message) for f, (_, status, message) in zip(factors, paths)}
    failing = [f for f, (status, _) in results.items() if status != "ok"]
    if not failing:
        return None
    status, message = results[1.0]
    if len(failing) == len(results):
        low, high = robot.d_star_uncertainty
        scales = f"any d* from x{low:g} to x{high:g} the estimate" if len(results) > 1 \
            else "the d* estimate"
        return status, f"the arm cannot follow the plan at {scales} (at the estimate: {message})"
    if status != "ok":  # followable only at scales other than the estimate
        scales = ", ".join(f"x{f:.3g}" for f in sorted(set(results) - set(failing)))
        return "weak", (f"the arm cannot follow the plan at the d* estimate ({message}); it "
                        f"could were d* {scales} the estimate")
    scales = ", ".join(f"x{f:.3g}" for f in sorted(failing))
    return "ok", f"{D_STAR_FINDING} {scales} the estimate ({results[failing[0]][1]})"


#: A closed-form solution is a guess where the camera Jacobian's smallest singular value
#: is at least this many times the IK's sigma_threshold: there the damped least squares are
#: undamped Newton steps and converge to that solution (:func:`closed_form_guesses`).
NEWTON_SIGMA_FACTOR = 2.0


def closed_form_guesses(kin: ArmKinematics, X_WC, q_initial) -> np.ndarray | None:
    """(K, N, 6) the closed-form IK's joints (:class:`.analytic_ik.AnalyticIK`) of the
    camera poses X_WC (K, N, 4, 4) on the branch of q_initial (6,): the guesses that spare
    :func:`~.kinematics.joint_paths` its iterations with the same joints (to the IK
    tolerance). NaN rows where that branch does not reach a pose within the joint limits,
    or where the damped least squares would not be plain Newton steps (the Jacobian's
    smallest singular value below NEWTON_SIGMA_FACTOR x IK_SIGMA_THRESHOLD: near a
    singularity they crawl and stop within the follow tolerance, elsewhere). None for an
    arm without a closed form."""
    ik = _analytic_ik(kin)
    if ik is None:
        return None
    q, ok = ik.solve_branch(X_WC.reshape(-1, 4, 4), q_initial, limit_margin_rad=0.0)
    if ok.any():
        J = []
        for q_k in q[ok]:
            kin.plant.SetPositions(kin.context, q_k)
            J.append(camera_jacobian(kin.plant, kin.context, kin.frame_C))
        sigma_min = np.linalg.svd(np.array(J), compute_uv=False)[:, -1]
        ok[ok] = sigma_min >= NEWTON_SIGMA_FACTOR * IK_SIGMA_THRESHOLD
    q[~ok] = np.nan
    return q.reshape(X_WC.shape[:2] + (6,))


#: The closed-form IK of each arm, or None where it has none (built once: it reads the plant).
_ANALYTIC_IK = weakref.WeakKeyDictionary()


def _analytic_ik(kin: ArmKinematics) -> AnalyticIK | None:
    if kin not in _ANALYTIC_IK:
        try:
            _ANALYTIC_IK[kin] = AnalyticIK(kin)
        except ValueError:  # not of the UR family's shape: the iterations alone
            _ANALYTIC_IK[kin] = None
    return _ANALYTIC_IK[kin]


def is_d_star_finding(warning: str) -> bool:
    """Whether a plan's warning (plan.warnings) is only a finding of the d* range: the arm
    follows the plan at the d* estimate but would not at some other scale of
    robot.d_star_uncertainty (the ("ok", warning) verdict of :func:`joint_path_verdict`).
    Nothing for a user to act on; ``ivs-drake run`` prints it with ``--verbose`` only."""
    return warning.startswith(D_STAR_FINDING)
