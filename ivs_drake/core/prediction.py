"""Image predicted from the scaled pose Y = [t; theta*u] (paper eqs. 13-16), and its Jacobian.

Given a scaled Euclidean reconstruction (:mod:`ivs_drake.core.reconstruction`): the
desired image m*_j, the plane normal n* (in D), k_j = d_j / Z*_j and rho*_j = Z*_j / d*,
the camera at Y (t = p_DC / d*, theta*u of R_DC) sees (docs/method.md sec. 5)::

    H_k = R_k^T - R_k^T t_k n*^T,   (Z_jk / Z*_j) m_jk = H_k m*_j + k_j R_k^T t_k,
    rho_jk = Z_jk / d* = (Z_jk / Z*_j) rho*_j.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite_array, check_positive_scalar
from .camera import (
    check_intrinsic_matrix,
    homogeneous,
    normalized_to_pixels_unchecked,
    pixels_to_normalized,
    pixels_to_normalized_unchecked,
)
from .interaction import interaction_matrix_pixels_unchecked, interaction_matrix_rho
from .rotation import L_w_inv_unchecked, rotation_from_thetau_unchecked, thetau_from_rotation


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
    (rho <= 0). For repeated calls on validated data use :func:`predict_unchecked` with
    ``m_star_h = prediction_m_star(recon, K)``: the same result without the checks.
    """
    Y = as_finite_array(Y, "Y", (6,))
    K = check_intrinsic_matrix(K)
    m_star_h = homogeneous(pixels_to_normalized_unchecked(recon.uv_star, K))
    uv, rho, _, _ = predict_unchecked(Y, m_star_h, recon.n_star, recon.kappa, recon.rho_star, K)
    if np.any(rho <= 0):
        bad = (np.flatnonzero(rho <= 0) + 1).tolist()  # 1-based, the paper's numbering
        raise ValueError(f"Y puts marks {bad} behind the camera (rho <= 0)")
    return uv, rho


def prediction_m_star(recon, K) -> np.ndarray:
    """Homogeneous normalized desired marks m*_j (n, 3) = A^-1 p*_j of recon.uv_star."""
    return homogeneous(pixels_to_normalized(recon.uv_star, K))


def predict_unchecked(Y, m_star_h, n_star, kappa, rho_star, K):
    """:func:`predict_image` at one configuration Y (6,) or many (N, 6), unchecked: for
    validated data in inner loops. m_star_h (n, 3) from :func:`prediction_m_star`.

    Returns:
        uv (..., n, 2) pixels, rho (..., n) = Z / d* (<= 0: behind the camera, not
        raised), R_DC (..., 3, 3) and P (..., n, 3), the vectors (Z_j / Z*_j) m_j of eq. 15
        (the marks' directions in C, scaled), which the facing constraint reuses.
    """
    Y = np.asarray(Y, dtype=float)
    R_DC = rotation_from_thetau_unchecked(Y[..., 3:])
    uv, depth_ratio, P = project_eq15_unchecked(R_DC, Y[..., :3], m_star_h, n_star, kappa, K)
    return uv, depth_ratio * rho_star, R_DC, P


def project_eq15_unchecked(R_DC, t, m_star_h, n_star, kappa, K):
    """Eq. 15 at the pose (R_DC (..., 3, 3), t (..., 3)), unchecked: for validated data in
    inner loops (the prediction, the reconstruction's refinement).

    Returns pixels uv (..., n, 2), Z_j / Z*_j (..., n) and P (..., n, 3), the vectors
    (Z_j / Z*_j) m_j = H m*_j + k_j R_DC^T t. A mark in the camera's plane (Z_j = 0) gives
    non-finite pixels, without a warning.
    """
    a = t[..., None, :] @ R_DC  # (R_DC^T t)^T = t^T R_DC, (..., 1, 3)
    # (H m*_j)^T = m*_j^T (R_DC - n* a^T), H = R_DC^T - a n*^T; eq. 15 adds k_j a.
    P = m_star_h @ R_DC + (kappa - m_star_h @ n_star)[:, None] * a
    z = P[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = P[..., :2] / z[..., None]
    return normalized_to_pixels_unchecked(xy, K), z, P


def M_matrix(Y, d_star) -> np.ndarray:
    """M (6, 6) mapping dY/dt to the camera twist T_c = [v; w] in C (eq. 6, docs/method.md sec. 5).

    ``M = [[d* R_DC^T, 0], [0, L_w^-1(theta*u)]]``: v = d* R_DC^T dt/dt (t = p_DC / d*)
    and w = L_w^-1 d(theta*u)/dt, for dR_DC/dt = R_DC [w]_x.
    """
    Y = as_finite_array(Y, "Y", (6,))
    d_star = check_positive_scalar(d_star, "d_star")
    return _M_unchecked(Y, d_star)


def _M_unchecked(Y: np.ndarray, d_star: float) -> np.ndarray:
    """:func:`M_matrix` without validation."""
    M = np.zeros((6, 6))
    M[:3, :3] = d_star * rotation_from_thetau_unchecked(Y[3:]).T
    M[3:, 3:] = L_w_inv_unchecked(Y[3:])
    return M


def image_jacobian_Y(uv, rho, Y, K) -> np.ndarray:
    """ds/dY (2n, 6) = L_p M of the pixel features at Y (eqs. 6, 20), independent of d*.

    Args:
        uv: (n, 2) pixels and rho (n,) = Z / d* seen at Y (e.g. from :func:`predict_image`).
        Y: (6,) [t; theta*u]. K: (3, 3) intrinsic matrix.

    The d* of M cancels the 1/d* of L_p, so both are evaluated with d* = 1. For repeated
    calls on validated data, :func:`image_jacobian_Y_unchecked` gives the same without the
    checks.
    """
    return interaction_matrix_rho(uv, rho, 1.0, K) @ M_matrix(Y, 1.0)


def image_jacobian_Y_unchecked(uv, rho, Y, K) -> np.ndarray:
    """:func:`image_jacobian_Y` without validation (same arguments and result): for
    validated data in inner loops (the planner's repulsive forces)."""
    return interaction_matrix_pixels_unchecked(uv, rho, K) @ _M_unchecked(Y, 1.0)
