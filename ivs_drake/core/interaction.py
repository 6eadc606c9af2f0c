"""The interaction matrix of image points (paper eq. 20, docs/method.md sec. 3).

For a point with normalized coordinates (x, y) and depth Z in the camera frame C,
d[x, y]/dt = L_m T_c, where T_c = [v; w] is the camera twist (linear then angular
velocity, both expressed in C; ViSP's order, not Drake's [w; v]).
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite_array, as_points, same_count
from .camera import check_intrinsic_matrix, pixels_to_normalized


def interaction_matrix(xy, Z) -> np.ndarray:
    """Interaction matrix (2n, 6) of n normalized points (n, 2) at depths Z (n,).

    Rows 2j, 2j+1 belong to point j (eq. 20)::

        L_m = [[-1/Z,   0,  x/Z,  x*y,   -(1+x^2),  y],
               [  0,  -1/Z, y/Z, 1+y^2,   -x*y,    -x]]

    Columns follow T_c = [v; w] expressed in C. Raises ValueError on Z <= 0.
    """
    xy = as_points(xy, "xy")
    Z = as_finite_array(Z, "Z", (None,))
    same_count("xy", xy, "Z", Z)
    if np.any(Z <= 0):
        raise ValueError(f"depths Z must be > 0, got points {np.flatnonzero(Z <= 0).tolist()}")
    S = _S(xy, Z)
    Q = _Q(xy)
    return np.concatenate([S, Q], axis=2).reshape(-1, 6)


def interaction_matrix_pixels(uv, Z, K) -> np.ndarray:
    """Interaction matrix (2n, 6) of pixel points (n, 2): L_p = A2 L_m, A2 = A[:2, :2].

    d[u, v]/dt = L_p T_c, with T_c = [v; w] in C.
    """
    K = check_intrinsic_matrix(K)
    L_m = interaction_matrix(pixels_to_normalized(uv, K), Z)
    return _apply_A2(L_m, K)


def interaction_matrix_rho(uv, rho, d_star, K) -> np.ndarray:
    """Pixel interaction matrix (2n, 6) in the rho form [A2 S / d*, A2 Q] (eq. 20).

    With Z_j = rho_j d*, L_m = [S_j / d*, Q_j] where
    ``S_j = [[-1/rho_j, 0, x/rho_j], [0, -1/rho_j, y/rho_j]]`` and Q_j the rotational
    part of :func:`interaction_matrix`. Equal to ``interaction_matrix_pixels(uv,
    rho * d_star, K)``.
    """
    d_star = float(d_star)
    if not np.isfinite(d_star) or d_star <= 0:
        raise ValueError(f"d_star must be a finite distance > 0, got {d_star}")
    rho = as_finite_array(rho, "rho", (None,))
    return interaction_matrix_pixels(uv, rho * d_star, K)


def _S(xy: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Translational blocks (n, 2, 3) of eq. 20."""
    x, y = xy[:, 0], xy[:, 1]
    inv_Z = 1.0 / Z
    zero = np.zeros_like(x)
    return np.stack(
        [np.stack([-inv_Z, zero, x * inv_Z], -1), np.stack([zero, -inv_Z, y * inv_Z], -1)], 1
    )


def _Q(xy: np.ndarray) -> np.ndarray:
    """Rotational blocks (n, 2, 3) of eq. 20."""
    x, y = xy[:, 0], xy[:, 1]
    return np.stack(
        [np.stack([x * y, -(1 + x**2), y], -1), np.stack([1 + y**2, -x * y, -x], -1)], 1
    )


def _apply_A2(L_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Left-multiply each point's (2, 6) block of L_m by A2 = A[:2, :2]."""
    n = L_m.shape[0] // 2
    return np.einsum("ab,nbk->nak", K[:2, :2], L_m.reshape(n, 2, 6)).reshape(-1, 6)
