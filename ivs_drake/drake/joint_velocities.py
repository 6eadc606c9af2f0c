"""Joint velocities realizing a camera twist (docs/method.md sec. 7), pure numpy.

The camera twist T_c = [v; w] (in C) is mapped to joint velocities with a damped
pseudo-inverse of the camera Jacobian J_C(q) (:mod:`.camera_jacobian`), scaled to the
velocity limits, with the joint limits kept. No plant is needed here.

Example::

    qdot, info = joint_velocities(J, T_c, q, damping=0.05, sigma_threshold=0.05,
                                  qdot_max=qd_max, q_min=lo, q_max=hi,
                                  limit_margin_rad=0.1, dt_s=0.04)
"""

from __future__ import annotations

import math

import numpy as np

from ..core._checks import as_finite_array, check_positive_scalar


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
    check_positive_scalar(damping, "damping")
    check_positive_scalar(sigma_threshold, "sigma_threshold")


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
