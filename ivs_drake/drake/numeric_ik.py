"""Numeric inverse kinematics of the camera frame: damped Newton steps on the pose error.

:func:`solve_ik` puts frame C at a pose in W from a seed, within the joint limits; its
kernel :func:`_solve_ik` solves K problems in lockstep (one damped least-squares call an
iteration, :func:`.joint_velocities._dls_stack`), each bit for bit as alone. The arm's
closed form is :mod:`.analytic_ik`'s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform

from ..core._checks import as_finite_array
from .camera_jacobian import _camera_jacobian
from .joint_velocities import _check_damping, _dls_stack
from .transforms import as_rigid_transform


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
