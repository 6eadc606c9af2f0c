"""Image predicted from the scaled pose Y = [t; theta*u] (paper eqs. 13-16), and its Jacobian.

Given a scaled Euclidean reconstruction (:mod:`ivs_drake.core.reconstruction`): the
desired image m*_j, the plane normal n* (in D), k_j = d_j / Z*_j and rho*_j = Z*_j / d*,
the camera at Y (t = p_DC / d*, theta*u of R_DC) sees (docs/method.md sec. 5)::

    H_k = R_k^T - R_k^T t_k n*^T,   (Z_jk / Z*_j) m_jk = H_k m*_j + k_j R_k^T t_k,
    rho_jk = Z_jk / d* = (Z_jk / Z*_j) rho*_j.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import as_finite_array
from .camera import check_intrinsic_matrix, homogeneous, pixels_to_normalized
from .interaction import interaction_matrix_rho
from .rotation import L_w_inv, rotation_from_thetau, thetau_from_rotation


def Y_of(recon) -> np.ndarray:
    """The scaled pose Y = [t; theta*u] (6,) of a Reconstruction (Y_i of sec. 3.2)."""
    return np.concatenate([recon.t, thetau_from_rotation(recon.R_DC)])


def predict_image(Y, recon, K) -> tuple[np.ndarray, np.ndarray]:
    """Pixels uv (n, 2) and rho = Z / d* (n,) seen at the scaled pose Y (eqs. 13-16).

    Args:
        Y: (6,) [t; theta*u], t = p_DC / d*, theta*u of R_DC.
        recon: a :class:`~ivs_drake.core.reconstruction.Reconstruction`; its ``uv_star``
            (the model's desired image, the m*_j), ``n_star``, ``kappa`` and ``rho_star``.
        K: (3, 3) intrinsic matrix A.

    At Y = Y_of(recon) it gives the reconstruction's current image, at Y = 0 recon.uv_star.
    Raises ValueError on bad input or when a mark is predicted behind the camera
    (rho <= 0). For repeated calls on validated data use :func:`_predict` with
    ``m_star_h = prediction_m_star(recon, K)``: the same result without the checks.
    """
    Y = as_finite_array(Y, "Y", (6,))
    K = check_intrinsic_matrix(K)
    m_star_h = _normalized_h(recon.uv_star, K)
    uv, rho = _predict(Y, m_star_h, recon.n_star, recon.kappa, recon.rho_star, K)
    if np.any(rho <= 0):
        bad = np.flatnonzero(rho <= 0).tolist()
        raise ValueError(f"Y puts marks {bad} behind the camera (rho <= 0)")
    return uv, rho


def prediction_m_star(recon, K) -> np.ndarray:
    """Homogeneous normalized desired marks m*_j (n, 3) = A^-1 p*_j of recon.uv_star."""
    return homogeneous(pixels_to_normalized(recon.uv_star, K))


def _normalized_h(uv, K) -> np.ndarray:
    """Homogeneous normalized points (n, 3) = A^-1 [uv; 1] of pixels (n, 2), no checks."""
    m = np.ones((uv.shape[0], 3))
    m[:, 1] = (uv[:, 1] - K[1, 2]) / K[1, 1]
    m[:, 0] = (uv[:, 0] - K[0, 2] - K[0, 1] * m[:, 1]) / K[0, 0]
    return m


def _predict(Y, m_star_h, n_star, kappa, rho_star, K) -> tuple[np.ndarray, np.ndarray]:
    """:func:`predict_image` without validation; m_star_h (n, 3) homogeneous normalized m*.

    Returns uv (n, 2), rho (n,); a mark behind the camera gives rho <= 0 (not raised).
    """
    uv, depth_ratio = _project_eq15(_rodrigues(Y[3:]), Y[:3], m_star_h, n_star, kappa, K)
    return uv, depth_ratio * rho_star


def _project_eq15(R_DC, t, m_star_h, n_star, kappa, K) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (n, 2) and Z_j / Z*_j (n,) of eq. 15 at the pose (R_DC, t), no validation."""
    a = R_DC.T @ t
    # (H m*_j)^T = m*_j^T (R_DC - n* a^T), H = R_DC^T - a n*^T; eq. 15 adds k_j a.
    P = m_star_h @ R_DC + (kappa - m_star_h @ n_star)[:, None] * a
    return (P[:, :2] / P[:, 2:3]) @ K[:2, :2].T + K[:2, 2], P[:, 2]


def _rodrigues(thetau) -> np.ndarray:
    """R = cos(theta) I + sin(theta) [u]_x + (1 - cos(theta)) u u^T, without validation.

    The formula of :func:`~ivs_drake.core.rotation.rotation_from_thetau`, in scalar
    arithmetic for speed (called at every planning step).
    """
    x, y, z = float(thetau[0]), float(thetau[1]), float(thetau[2])
    theta = math.sqrt(x * x + y * y + z * z)
    if theta < 1e-8:
        return rotation_from_thetau(thetau)
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = x / theta, y / theta, z / theta
    v = 1.0 - c
    return np.array([[c + v * x * x, v * x * y - s * z, v * x * z + s * y],
                     [v * x * y + s * z, c + v * y * y, v * y * z - s * x],
                     [v * x * z - s * y, v * y * z + s * x, c + v * z * z]])


def M_matrix(Y, d_star) -> np.ndarray:
    """M (6, 6) mapping dY/dt to the camera twist T_c = [v; w] in C (eq. 6, docs/method.md sec. 5).

    ``M = [[d* R_DC^T, 0], [0, L_w^-1(theta*u)]]``: v = d* R_DC^T dt/dt (t = p_DC / d*)
    and w = L_w^-1 d(theta*u)/dt, for dR_DC/dt = R_DC [w]_x.
    """
    Y = as_finite_array(Y, "Y", (6,))
    d_star = float(d_star)
    if not np.isfinite(d_star) or d_star <= 0:
        raise ValueError(f"d_star must be a finite distance > 0, got {d_star}")
    M = np.zeros((6, 6))
    M[:3, :3] = d_star * rotation_from_thetau(Y[3:]).T
    M[3:, 3:] = L_w_inv(Y[3:])
    return M


def image_jacobian_Y(uv, rho, Y, K) -> np.ndarray:
    """ds/dY (2n, 6) = L_p M of the pixel features at Y (eqs. 6, 20), independent of d*.

    Args:
        uv: (n, 2) pixels and rho (n,) = Z / d* seen at Y (e.g. from :func:`predict_image`).
        Y: (6,) [t; theta*u]. K: (3, 3) intrinsic matrix.

    The d* of M cancels the 1/d* of L_p, so both are evaluated with d* = 1. For repeated
    calls on validated data, :func:`_image_jacobian_Y` gives the same without the checks.
    """
    return interaction_matrix_rho(uv, rho, 1.0, K) @ M_matrix(Y, 1.0)


def _image_jacobian_Y(uv, rho, Y, K) -> np.ndarray:
    """:func:`image_jacobian_Y` without validation (same arguments and result).

    L_m of eq. 20 with Z = rho (d* = 1) is written in place, mapped to pixels by A2, then
    multiplied by M(Y, 1) = blockdiag(R_DC^T, L_w^-1).
    """
    m = _normalized_h(uv, K)
    x, y, inv_rho = m[:, 0], m[:, 1], 1.0 / rho
    L_m = np.zeros((uv.shape[0], 2, 6))
    L_m[:, 0, 0] = L_m[:, 1, 1] = -inv_rho
    L_m[:, 0, 2], L_m[:, 1, 2] = x * inv_rho, y * inv_rho
    L_m[:, 0, 3], L_m[:, 0, 4], L_m[:, 0, 5] = x * y, -(1.0 + x * x), y
    L_m[:, 1, 3], L_m[:, 1, 4], L_m[:, 1, 5] = 1.0 + y * y, -x * y, -x
    L_p = np.empty_like(L_m)
    L_p[:, 0] = K[0, 0] * L_m[:, 0] + K[0, 1] * L_m[:, 1]
    L_p[:, 1] = K[1, 1] * L_m[:, 1]
    M = np.zeros((6, 6))
    M[:3, :3] = _rodrigues(Y[3:]).T
    M[3:, 3:] = _L_w_inv(Y[3:])
    return L_p.reshape(-1, 6) @ M


def _L_w_inv(thetau) -> np.ndarray:
    """L_w^-1 of :func:`~ivs_drake.core.rotation.L_w_inv` in scalar arithmetic, unchecked.

    The same matrix written as I - (1 - cos(theta)) / theta^2 [theta u]_x
    + (theta - sin(theta)) / theta^3 [theta u]_x^2 (the right Jacobian of SO(3)).
    """
    x, y, z = float(thetau[0]), float(thetau[1]), float(thetau[2])
    theta = math.sqrt(x * x + y * y + z * z)
    if theta < 1e-3:  # avoid the cancellation in theta - sin(theta)
        return L_w_inv(thetau)
    W = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    a = (1.0 - math.cos(theta)) / theta**2
    b = (theta - math.sin(theta)) / theta**3
    return np.eye(3) - a * W + b * (W @ W)


def rodrigues_batch(thetau) -> np.ndarray:
    """Rotations (N, 3, 3) of theta*u vectors (N, 3) of any norm (Rodrigues), unchecked.

    The batch form of :func:`_rodrigues`; |theta*u| may exceed pi (the "long way round"
    configurations of a global plan), the formula holds for every angle.
    """
    thetau = np.asarray(thetau, dtype=float)
    theta = np.linalg.norm(thetau, axis=1)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)  # sin(t) / t
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    x, y, z = thetau[:, 0], thetau[:, 1], thetau[:, 2]
    W = np.zeros((len(thetau), 3, 3))
    W[:, 0, 1], W[:, 0, 2], W[:, 1, 2] = -z, y, -x
    W[:, 1, 0], W[:, 2, 0], W[:, 2, 1] = z, -y, x
    return np.eye(3) + a[:, None, None] * W + b[:, None, None] * (W @ W)


def predict_batch(Y, m_star_h, n_star, kappa, rho_star, K):
    """Eq. 15 at many configurations Y (N, 6), unchecked: the batch form of :func:`_predict`.

    Returns:
        uv (N, n, 2) pixels, rho (N, n) = Z / d* (<= 0: behind the camera), R_DC (N, 3, 3)
        and P (N, n, 3), the vectors (Z_j / Z*_j) m_j of eq. 15 (the marks' directions in C,
        scaled), which the facing constraint reuses.
    """
    Y = np.asarray(Y, dtype=float)
    R = rodrigues_batch(Y[:, 3:])
    a = (Y[:, None, :3] @ R)[:, 0]  # (R_DC^T t)^T = t^T R_DC
    P = m_star_h @ R + (kappa - m_star_h @ n_star)[None, :, None] * a[:, None, :]
    z = P[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = P[..., :2] / z[..., None]
    uv = xy @ K[:2, :2].T + K[:2, 2]
    return uv, z * rho_star, R, P
