"""Arm kinematics for the servo loop: camera Jacobian, joint velocities, IK, joint paths.

docs/method.md sec. 7: the camera twist T_c = [v; w] (linear then angular velocity of the camera
frame C relative to the world, both expressed in C) is mapped to joint velocities with a
damped pseudo-inverse of the camera Jacobian J_C(q), scaled to the velocity limits, with
the joint limits kept. docs/method.md sec. 5 ("Joint space"): a planned camera path X_WC_k is
mapped to a joint path by inverse kinematics and checked against the joint limits.

Drake orders spatial vectors [w; v]; the paper (and ViSP) [v; w]. The conversion is done in
:func:`drake_to_paper_twist` / :func:`paper_to_drake_twist` and nowhere else.

``joint_velocities`` and ``damped_pseudoinverse_solve`` are pure numpy (no plant needed).

Example::

    J = camera_jacobian(plant, ctx, frame_C)                  # (6, n_q), rows [v; w] in C
    qdot, info = joint_velocities(J, T_c, q, damping=0.05, sigma_threshold=0.05,
                                  qdot_max=qd_max, q_min=lo, q_max=hi,
                                  limit_margin_rad=0.1, dt_s=0.04)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable

from ..core._checks import as_finite_array, check_rigid_poses

PATH_STATUSES = ("ok", "unreachable", "joint_limit")


def drake_to_paper_twist(V):
    """[w; v] (Drake's spatial-vector order) -> [v; w] (the paper's T_c order).

    V: (6,) vector or (6, k) matrix whose rows are in Drake's order (e.g. a Jacobian).
    """
    V = np.asarray(V, dtype=float)
    if V.shape[:1] != (6,):
        raise ValueError(f"V must have 6 rows, got shape {V.shape}")
    return _swap_halves(V)


def _swap_halves(V: np.ndarray) -> np.ndarray:
    """The rows [3:6] then [0:3] of V (6, ...): both twist conversions, unchecked."""
    return np.concatenate([V[3:], V[:3]])


def paper_to_drake_twist(T_c):
    """[v; w] (the paper's order) -> [w; v] (Drake's). Inverse of drake_to_paper_twist."""
    T_c = np.asarray(T_c, dtype=float)
    if T_c.shape[:1] != (6,):
        raise ValueError(f"T_c must have 6 rows, got shape {T_c.shape}")
    return _swap_halves(T_c)


def camera_pose(plant, plant_context, frame_C) -> np.ndarray:
    """X_WC (4, 4): pose of frame_C in the world at the context's positions."""
    return plant.CalcRelativeTransform(plant_context, plant.world_frame(), frame_C).GetAsMatrix4()


def camera_jacobian(plant, plant_context, frame_C) -> np.ndarray:
    """J_C (6, n_q) with T_c = J_C qdot, T_c = [v; w] of frame_C in the world, expressed in C.

    v is the velocity of C's origin. Taken with respect to qdot (for the arm's revolute
    joints qdot = v); n_q = plant.num_positions().
    """
    return _camera_jacobian(plant, plant_context, frame_C, plant.world_frame())


#: The point of frame C whose velocity J_C gives: C's origin (read only).
_ORIGIN = np.zeros(3)
_ORIGIN.flags.writeable = False


def _camera_jacobian(plant, plant_context, frame_C, world) -> np.ndarray:
    """:func:`camera_jacobian` with the plant's world frame given (the IK loop's form)."""
    return _swap_halves(plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kQDot, frame_C, _ORIGIN, world, frame_C))


def damped_pseudoinverse_solve(J, T, *, damping, sigma_threshold):
    """x = J^T (J J^T + mu^2 I)^-1 T, the damped least-squares solution of J x = T.

    Damping rule (Nakamura-Hanafusa / Chiaverini style, grown only near singularities):
    mu^2 = damping^2 * max(0, 1 - (sigma_min / sigma_threshold)^2), sigma_min the smallest
    singular value of J (m, n) among its min(m, n) ones. Far from a singularity
    (sigma_min >= sigma_threshold) mu = 0 and x is the exact (pseudo-)inverse solution; at a
    singularity mu = damping and |x| <= |T| / (2 damping).

    T: (m,). Returns (x (n,), sigma_min, mu). ValueError for damping or sigma_threshold
    not > 0, or J, T not finite arrays of shapes (m, n), (m,).
    """
    _check_damping(damping, sigma_threshold)
    J = as_finite_array(J, "J", (None, None))
    return _dls(J, as_finite_array(T, "T", (J.shape[0],)), damping, sigma_threshold)


def _check_damping(damping, sigma_threshold) -> None:
    if not damping > 0 or not sigma_threshold > 0:
        raise ValueError(f"damping and sigma_threshold must be > 0, got {damping}, "
                         f"{sigma_threshold}")


def _dls(J: np.ndarray, T: np.ndarray, damping: float, sigma_threshold: float):
    """:func:`damped_pseudoinverse_solve` unchecked (finite J (m, n), T (m,); damping,
    sigma_threshold > 0): the one-system case of :func:`_dls_stack`."""
    x, sigma_min, mu = _dls_stack(J[None], T[None], damping, sigma_threshold)
    return x[0], sigma_min[0], mu[0]


def _dls_stack(J: np.ndarray, T: np.ndarray, damping: float, sigma_threshold: float):
    """:func:`damped_pseudoinverse_solve` for M systems at once, unchecked: J (M, m, n), T
    (M, m) finite. One SVD call for the stack (numpy runs LAPACK on each matrix: the same
    factors as one by one), the products per matrix as for one system, the damping in
    Python floats as before: each system's x bit for bit as solved alone.

    Returns (x (M, n), sigma_min [M floats], mu [M floats]).
    """
    U, sigma, Vt = np.linalg.svd(J, full_matrices=False)
    sigma_min = sigma[:, -1].tolist()  # LAPACK's singular values come sorted, largest first
    mu2 = [damping**2 * max(0.0, 1.0 - (s / sigma_threshold) ** 2) for s in sigma_min]
    # V diag(sigma / (sigma^2 + mu^2)) U^T == J^T (J J^T + mu^2 I)^-1, stable at sigma = 0.
    # Far from singularities (every mu = 0 and sigma_min^2 > 0: the usual case) the same
    # numbers without the sum with zeros and the masked division.
    if max(mu2) == 0.0 and min(sigma_min) ** 2 > 0.0:
        gain = sigma / sigma**2
    else:
        denom = sigma**2 + np.array(mu2)[:, None]
        gain = np.divide(sigma, denom, out=np.zeros_like(sigma), where=denom > 0)
    UtT = np.matmul(np.swapaxes(U, -1, -2), T[..., None])[..., 0]
    x = np.matmul(np.swapaxes(Vt, -1, -2), (gain * UtT)[..., None])[..., 0]
    return x, sigma_min, [math.sqrt(m) for m in mu2]


def joint_velocities(J, T_c, q, *, damping, sigma_threshold, qdot_max, q_min, q_max,
                     limit_margin_rad, dt_s):
    """Joint velocities qdot (n,) realizing the camera twist T_c (6,) = [v; w] in C (sec. 7).

    1. Damped least squares (see :func:`damped_pseudoinverse_solve`; damping,
       sigma_threshold are its parameters) of J (6, n) qdot = T_c.
    2. Joint limits, margin: a joint with q_i <= q_min_i + limit_margin_rad and qdot_i < 0
       (or q_i >= q_max_i - limit_margin_rad and qdot_i > 0) is stopped: its column of J is
       removed and step 1 is redone with the other joints (repeated until no new joint stops).
    3. Velocity limits: qdot is scaled uniformly by s_v = min(1, min_i qdot_max_i / |qdot_i|),
       so |qdot_i| <= qdot_max_i with the direction kept.
    4. Joint limits, step: qdot is scaled uniformly again by s_q <= 1 so that q + qdot dt_s
       stays inside [q_min, q_max] (direction kept; a joint already outside its limits may
       only move back toward them).

    Returns (qdot, info), info a dict: "scale" = s_v s_q, "velocity_scale" s_v, "step_scale"
    s_q, "sigma_min" of the full J, "damping" mu used in the final solve, "limit_hit" (n,) bool
    (joint stopped at its margin, or the joint that set s_q < 1), "stopped" (n,) bool.
    """
    J = as_finite_array(J, "J", (6, None))
    n = J.shape[1]
    T_c = as_finite_array(T_c, "T_c", (6,))
    q = as_finite_array(q, "q", (n,))
    qdot_max, q_min, q_max = check_joint_velocity_limits(
        n, damping=damping, sigma_threshold=sigma_threshold, qdot_max=qdot_max, q_min=q_min,
        q_max=q_max, limit_margin_rad=limit_margin_rad, dt_s=dt_s)
    return joint_velocities_unchecked(
        J, T_c, q, damping=damping, sigma_threshold=sigma_threshold, qdot_max=qdot_max,
        q_min=q_min, q_max=q_max, limit_margin_rad=limit_margin_rad, dt_s=dt_s)


def check_joint_velocity_limits(n: int, *, damping, sigma_threshold, qdot_max, q_min, q_max,
                                limit_margin_rad, dt_s) -> tuple:
    """:func:`joint_velocities`' parameters for n joints checked (ValueError naming a bad
    one): (qdot_max, q_min, q_max) as finite (n,) arrays, for
    :func:`joint_velocities_unchecked` (e.g. a controller checks them once)."""
    qdot_max = as_finite_array(qdot_max, "qdot_max", (n,))
    q_min, q_max = as_finite_array(q_min, "q_min", (n,)), as_finite_array(q_max, "q_max", (n,))
    if np.any(qdot_max <= 0):
        raise ValueError("qdot_max must be > 0 for every joint")
    if np.any(q_min >= q_max):
        raise ValueError("q_min must be < q_max for every joint")
    if not limit_margin_rad >= 0 or not dt_s > 0:
        raise ValueError(f"need limit_margin_rad >= 0 and dt_s > 0, got {limit_margin_rad}, "
                         f"{dt_s}")
    _check_damping(damping, sigma_threshold)
    return qdot_max, q_min, q_max


def joint_velocities_unchecked(J, T_c, q, *, damping, sigma_threshold, qdot_max, q_min, q_max,
                               limit_margin_rad, dt_s):
    """:func:`joint_velocities` unchecked: J (6, n), T_c (6,), q (n,) finite arrays, the
    other parameters as :func:`check_joint_velocity_limits` returns and accepts them."""
    n = J.shape[1]
    stopped = np.zeros(n, dtype=bool)
    qdot, sigma_min, mu = _dls(J, T_c, damping, sigma_threshold)
    low, high = q <= q_min + limit_margin_rad, q >= q_max - limit_margin_rad
    for _ in range(n):
        blocked = ~stopped & ((low & (qdot < 0)) | (high & (qdot > 0)))
        if not blocked.any():
            break
        stopped |= blocked
        qdot = np.zeros(n)
        if not stopped.all():
            free = ~stopped
            qdot[free], _, mu = _dls(J[:, free], T_c, damping, sigma_threshold)
    # Steps 3 and 4 on the n joints in Python floats (a few numbers: faster than numpy).
    rates = qdot.tolist()
    s_v = min([1.0, *(top / abs(rate) for top, rate in zip(qdot_max.tolist(), rates)
                      if rate != 0.0)])
    rates = [s_v * rate for rate in rates]
    ratios = []
    for rate, q_i, lo, hi in zip(rates, q.tolist(), q_min.tolist(), q_max.tolist()):
        step = rate * dt_s
        room = hi - q_i if step > 0 else lo - q_i  # signed room toward the motion
        ratios.append(max(room / step, 0.0) if step != 0 else math.inf)
    s_q = min(1.0, min(ratios))
    qdot = np.array([s_q * rate for rate in rates])
    limit_hit = stopped | ((np.array(ratios) <= s_q) & (s_q < 1.0))
    info = {"scale": s_v * s_q, "velocity_scale": s_v, "step_scale": s_q,
            "sigma_min": sigma_min, "damping": mu, "limit_hit": limit_hit, "stopped": stopped}
    return qdot, info


def _limits(plant, q_min, q_max) -> tuple[np.ndarray, np.ndarray]:
    """Position limits (n_q,) x 2: the given ones (+-inf allowed, NaN not) or the plant's."""
    n = plant.num_positions()
    lo = plant.GetPositionLowerLimits() if q_min is None else np.asarray(q_min, dtype=float)
    hi = plant.GetPositionUpperLimits() if q_max is None else np.asarray(q_max, dtype=float)
    for name, value in (("q_min", lo), ("q_max", hi)):
        if value.shape != (n,) or np.isnan(value).any():
            raise ValueError(f"{name} must be ({n},) without NaN, got shape {value.shape}")
    if np.any(lo >= hi):
        raise ValueError("q_min must be < q_max for every joint")
    return lo, hi


class PoseError(NamedTuple):
    """Residual of an IK solve: position (m), rotation angle (rad), iterations used."""

    position_m: float
    rotation_rad: float
    iterations: int

    def __str__(self) -> str:
        """The residual as a message shows it: millimetres, degrees, iterations."""
        return (f"IK error {1e3 * self.position_m:.2f} mm, "
                f"{math.degrees(self.rotation_rad):.2f} deg, {self.iterations} iterations")


def _pose_error_C(X_WC: RigidTransform, X_WCd: RigidTransform) -> np.ndarray:
    """e (6,) = [p_CCd; theta*u(R_CCd)] in C: the twist direction toward the desired pose."""
    X_CCd = X_WC.InvertAndCompose(X_WCd)
    angle_axis = X_CCd.rotation().ToAngleAxis()
    return np.concatenate([X_CCd.translation(), angle_axis.angle() * angle_axis.axis()])


def as_rigid_transform(X, name: str) -> RigidTransform:
    """``X`` (RigidTransform or (4, 4) array) as a RigidTransform; ValueError naming ``name``
    if it is not finite, its rotation block not a rotation, or its last row not
    [0, 0, 0, 1]."""
    if isinstance(X, RigidTransform):
        return X
    X = as_finite_array(X, name, (4, 4))
    check_rigid_poses(X, name)
    return RigidTransform(X)


#: solve_ik's defaults: the damped least squares' damping and sigma_threshold, the largest
#: joint step of one iteration (rad).
IK_DAMPING, IK_SIGMA_THRESHOLD, IK_MAX_STEP_RAD = 1e-2, 1e-2, 0.5


def solve_ik(plant, plant_context, frame_C, X_WC_desired, q_seed, *, tol_m, tol_rad,
             max_iters, q_min=None, q_max=None, damping=IK_DAMPING,
             sigma_threshold=IK_SIGMA_THRESHOLD, max_step_rad=IK_MAX_STEP_RAD):
    """Joint positions q putting frame_C at X_WC_desired (4x4 or RigidTransform, in W).

    Damped Newton iterations on the 6D pose error e = [p_CCd; theta*u(R_CCd)] (in C):
    q += clip(DLS(J_C, e)), the step scaled uniformly to at most max_step_rad per joint
    (damping, sigma_threshold: see damped_pseudoinverse_solve), q clamped to [q_min, q_max]
    (default: the plant's position limits) after every step. Deterministic. Leaves the
    context's positions at the returned q. q_seed (n_q,) rad; tol_m (m), tol_rad (rad) >= 0;
    max_iters an int >= 0.

    Returns (q (n_q,), ok, PoseError): ok when |p_CCd| <= tol_m and |theta| <= tol_rad.
    ValueError naming a bad argument.
    """
    X_d = as_rigid_transform(X_WC_desired, "X_WC_desired")
    q = as_finite_array(q_seed, "q_seed", (plant.num_positions(),))
    lo, hi = _limits(plant, q_min, q_max)
    ik = _ik_options(tol_m, tol_rad, max_iters, damping, sigma_threshold, max_step_rad)
    Q, ok, errors = _solve_ik(plant, plant_context, frame_C, [X_d], q[None], lo, hi, **ik)
    return Q[0], ok[0], errors[0]


def _ik_options(tol_m, tol_rad, max_iters, damping=IK_DAMPING,
                sigma_threshold=IK_SIGMA_THRESHOLD, max_step_rad=IK_MAX_STEP_RAD) -> dict:
    """The IK options, checked, as :func:`_solve_ik`'s keyword arguments."""
    if not tol_m >= 0 or not tol_rad >= 0:
        raise ValueError(f"tol_m and tol_rad must be >= 0, got {tol_m}, {tol_rad}")
    if isinstance(max_iters, bool) or int(max_iters) != max_iters or max_iters < 0:
        raise ValueError(f"max_iters must be an integer >= 0, got {max_iters!r}")
    if not max_step_rad > 0:
        raise ValueError(f"max_step_rad must be > 0, got {max_step_rad}")
    _check_damping(damping, sigma_threshold)
    return {"tol_m": float(tol_m), "tol_rad": float(tol_rad), "max_iters": int(max_iters),
            "damping": damping, "sigma_threshold": sigma_threshold,
            "max_step_rad": max_step_rad}


def _solve_ik(plant, ctx, frame_C, targets, Q, lo, hi, *, tol_m, tol_rad, max_iters,
              damping, sigma_threshold, max_step_rad):
    """:func:`solve_ik` unchecked, for K problems in lockstep: targets K RigidTransform, Q
    (K, n_q) finite seeds, lo < hi (n_q,) (+-inf allowed), the options as
    :func:`_ik_options` checks them. Per iteration, each problem still moving gets its
    forward kinematics and Jacobian from the plant, and they all share one damped
    least-squares call (:func:`_dls_stack`): each problem's q, verdict and residual are bit
    for bit those of solving it alone. The context is left at the last problem evaluated.

    Returns (Q (K, n_q), ok [K bools], [K PoseError]).
    """
    world = plant.world_frame()
    Q = np.minimum(np.maximum(Q, lo), hi)
    ok, errors = [False] * len(targets), [None] * len(targets)
    active = range(len(targets))
    for it in range(max_iters + 1):
        E, J, moving = [], [], []
        for j in active:
            plant.SetPositions(ctx, Q[j])
            e = _pose_error_C(plant.CalcRelativeTransform(ctx, world, frame_C), targets[j])
            p, w = e[:3], e[3:]
            err_m, err_rad = math.sqrt(p.dot(p)), math.sqrt(w.dot(w))  # np.linalg.norm's
            if err_m <= tol_m and err_rad <= tol_rad:
                ok[j], errors[j] = True, PoseError(err_m, err_rad, it)
            elif it == max_iters:
                errors[j] = PoseError(err_m, err_rad, max_iters)
            else:
                E.append(e)
                J.append(_camera_jacobian(plant, ctx, frame_C, world))
                moving.append(j)
        if not moving:
            break
        dQ = _dls_stack(np.array(J), np.array(E), damping, sigma_threshold)[0]
        biggest = np.abs(dQ).max(axis=1)
        capped = biggest > max_step_rad
        if capped.any():
            dQ[capped] *= (max_step_rad / biggest[capped])[:, None]
        Q[moving] = np.minimum(np.maximum(Q[moving] + dQ, lo), hi)
        active = moving
    return Q, ok, errors


def joint_path(plant, plant_context, frame_C, X_WC_path, q_start, *, tol_m, tol_rad, max_iters,
               limit_margin_rad, max_joint_step_rad, q_min=None, q_max=None,
               follow_tol_m=0.0, follow_tol_rad=0.0):
    """Joint path q_path (N, n_q) following the camera poses X_WC_path (N, 4, 4) (sec. 5).

    Each pose is solved by solve_ik (limits [q_min, q_max], default the plant's), seeded
    with the previous solution (q_start for the first pose). A pose whose iterations end
    within (follow_tol_m, follow_tol_rad) of it without reaching (tol_m, tol_rad), as near a
    singularity where the damped steps crawl, counts as followed: the servo's image feedback
    absorbs such residuals. Status, at the first failure:
      "unreachable": a pose not reached within the follow tolerance even without limits,
          or a jump max_i |q_k,i - q_k-1,i| > max_joint_step_rad (a branch switch);
      "joint_limit": a pose reached only by crossing a limit, or a joint within
          limit_margin_rad of a limit;
      "ok" otherwise. On failure q_path holds the poses solved before it (fewer than N rows).

    Every argument is checked once, before the first pose (ValueError naming it); the poses
    are then solved by the unchecked kernel of solve_ik.

    Returns (q_path, status, message).
    """
    X_path = as_finite_array(X_WC_path, "X_WC_path", (None, 4, 4))
    check_rigid_poses(X_path, "X_WC_path")
    return _joint_paths(plant, plant_context, frame_C, X_path[None], *_path_arguments(
        plant, q_start, q_min, q_max, tol_m, tol_rad, max_iters, limit_margin_rad,
        max_joint_step_rad, follow_tol_m, follow_tol_rad))[0]


def joint_paths(plant, plant_context, frame_C, X_WC_paths, q_start, *, tol_m, tol_rad,
                max_iters, limit_margin_rad, max_joint_step_rad, q_min=None, q_max=None,
                follow_tol_m=0.0, follow_tol_rad=0.0, guesses=None) -> list:
    """:func:`joint_path` for K paths of N poses each, X_WC_paths (K, N, 4, 4), all from
    q_start (n_q,), with joint_path's options: a list of K (q_path, status, message), each
    bit for bit what joint_path gives for its path. The paths advance pose by pose
    together, their IK problems in lockstep (:func:`_solve_ik`: one damped least-squares
    call per iteration for them all); a path drops out at its first failure. ValueError
    naming a bad argument.

    guesses: optional (K, N, n_q) joints near each pose's solution (e.g. the closed-form
    IK's on the start's branch; NaN rows: none). A guess within max_joint_step_rad of the
    previous pose's joints (each joint moved by whole turns to the value nearest them)
    seeds that pose's IK instead of them: an exact guess is accepted at once, without a
    step (the verdicts are then those of the previous-pose seed to the IK tolerance)."""
    X = as_finite_array(X_WC_paths, "X_WC_paths", (None, None, 4, 4))
    check_rigid_poses(X, "X_WC_paths")
    if guesses is not None:
        guesses = np.asarray(guesses, dtype=float)
        if guesses.shape != X.shape[:2] + (plant.num_positions(),):
            raise ValueError(f"guesses must be {X.shape[:2] + (plant.num_positions(),)}, "
                             f"got {guesses.shape}")
    return _joint_paths(plant, plant_context, frame_C, X, *_path_arguments(
        plant, q_start, q_min, q_max, tol_m, tol_rad, max_iters, limit_margin_rad,
        max_joint_step_rad, follow_tol_m, follow_tol_rad), guesses)


def _path_arguments(plant, q_start, q_min, q_max, tol_m, tol_rad, max_iters, limit_margin_rad,
                    max_joint_step_rad, follow_tol_m, follow_tol_rad) -> tuple:
    """joint_path's arguments checked: (q_start, lo, hi, ik options, limit_margin_rad,
    max_joint_step_rad, (follow_m, follow_rad)), as :func:`_joint_paths` takes them."""
    lo, hi = _limits(plant, q_min, q_max)
    q0 = as_finite_array(q_start, "q_start", (plant.num_positions(),))
    ik = _ik_options(tol_m, tol_rad, max_iters)
    if not limit_margin_rad >= 0 or not max_joint_step_rad > 0:
        raise ValueError(f"need limit_margin_rad >= 0 and max_joint_step_rad > 0, got "
                         f"{limit_margin_rad}, {max_joint_step_rad}")
    follow = (max(follow_tol_m, tol_m), max(follow_tol_rad, tol_rad))
    return q0, lo, hi, ik, limit_margin_rad, max_joint_step_rad, follow


def _joint_paths(plant, ctx, frame_C, X, q0, lo, hi, ik, limit_margin_rad, max_joint_step_rad,
                 follow, guesses=None) -> list:
    """:func:`joint_paths` unchecked: X (K, N, 4, 4) rigid, the rest as _path_arguments
    gives it (q0 (n_q,), or (K, n_q): path j from q0[j]), guesses (K, N, n_q) or None."""
    n = q0.shape[-1]
    q_prev = np.repeat(q0[None], len(X), axis=0) if q0.ndim == 1 else np.array(q0, float)
    solved = [[] for _ in X]
    outcome = [None] * len(X)
    for k in range(X.shape[1]):
        active = [j for j, done in enumerate(outcome) if done is None]
        if not active:
            break
        targets = [RigidTransform(X[j, k]) for j in active]
        seeds = q_prev[active]
        if guesses is not None:
            guess = seeds + (guesses[active, k] - seeds + np.pi) % (2 * np.pi) - np.pi
            near = np.abs(guess - seeds).max(axis=1) <= max_joint_step_rad  # False: NaN
            seeds[near] = guess[near]
        Q, ok, errors = _solve_ik(plant, ctx, frame_C, targets, seeds, lo, hi, **ik)
        for i, j in enumerate(active):
            status, message = _path_step(plant, ctx, frame_C, targets[i], Q[i], ok[i],
                                         errors[i], q_prev[j], lo, hi, ik, limit_margin_rad,
                                         max_joint_step_rad, follow)
            if status != "ok":
                outcome[j] = (np.array(solved[j]).reshape(-1, n), status, f"pose {k}: {message}")
            else:
                solved[j].append(message)
                q_prev[j] = message
    return [done if done is not None else (np.array(q_path), "ok", f"{len(q_path)} poses reached")
            for done, q_path in zip(outcome, solved)]


def _path_step(plant, ctx, frame_C, X_WC: RigidTransform, q, ok, err, q_prev, lo, hi, ik,
               limit_margin_rad, max_joint_step_rad, follow):
    """The verdict on one pose of a joint path, solved at q (ok, err) from q_prev:
    ("ok", q) or (status, reason)."""
    ok = ok or (err.position_m <= follow[0] and err.rotation_rad <= follow[1])
    if not ok:
        free = np.full(len(q_prev), np.inf)
        if _solve_ik(plant, ctx, frame_C, [X_WC], q_prev[None], -free, free, **ik)[1][0]:
            return "joint_limit", "reachable only beyond the joint limits"
        return "unreachable", (f"not reached (error {err.position_m:.3g} m, "
                               f"{err.rotation_rad:.3g} rad after {err.iterations} iterations)")
    jump = np.abs(q - q_prev)
    if jump.max() > max_joint_step_rad:
        i = int(jump.argmax())
        return "unreachable", (f"joint {i} jumps {jump[i]:.3g} rad > {max_joint_step_rad} "
                               "(branch switch)")
    margin = np.minimum(q - lo, hi - q)
    if margin.min() < limit_margin_rad:
        i = int(margin.argmin())
        return "joint_limit", (f"joint {i} at q = {q[i]:.4g} rad is {margin[i]:.3g} rad from "
                               f"its limit [{lo[i]:.4g}, {hi[i]:.4g}] (margin "
                               f"{limit_margin_rad})")
    return "ok", q
