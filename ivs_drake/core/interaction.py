"""The interaction matrix of image points (paper eq. 20, docs/method.md sec. 3).

For a point with normalized coordinates (x, y) and depth Z in the camera frame C,
d[x, y]/dt = L_m T_c, where T_c = [v; w] is the camera twist (linear then angular
velocity, both expressed in C; ViSP's order, not Drake's [w; v]).

Eq. 20 is written once, in :func:`interaction_blocks_unchecked`; the public functions
validate their input and call it. The ``_unchecked`` kernels are for validated data in
inner loops (the planner's Jacobian, the tracking law at every video frame).
"""

from __future__ import annotations

import numpy as np

from ._checks import (
    as_finite_array,
    as_points,
    check_positive_depths,
    check_positive_scalar,
    same_count,
)
from .camera import check_intrinsic_matrix, pixels_to_normalized_unchecked


def interaction_matrix(xy, Z) -> np.ndarray:
    """Interaction matrix (2n, 6) of n normalized points (n, 2) at depths Z (n,).

    Rows 2j, 2j+1 belong to point j (eq. 20)::

        L_m = [[-1/Z,   0,  x/Z,  x*y,   -(1+x^2),  y],
               [  0,  -1/Z, y/Z, 1+y^2,   -x*y,    -x]]

    Columns follow T_c = [v; w] expressed in C. Raises ValueError on Z <= 0.
    """
    xy, Z = _points_and_depths(xy, "xy", Z)
    return interaction_blocks_unchecked(xy, Z).reshape(-1, 6)


def interaction_matrix_pixels(uv, Z, K) -> np.ndarray:
    """Interaction matrix (2n, 6) of pixel points (n, 2): L_p = A2 L_m, A2 = A[:2, :2].

    d[u, v]/dt = L_p T_c, with T_c = [v; w] in C. Raises ValueError on Z <= 0.
    """
    uv, Z = _points_and_depths(uv, "uv", Z)
    return interaction_matrix_pixels_unchecked(uv, Z, check_intrinsic_matrix(K))


def interaction_matrix_rho(uv, rho, d_star, K) -> np.ndarray:
    """Pixel interaction matrix (2n, 6) in the rho form [A2 S / d*, A2 Q] (eq. 20).

    With Z_j = rho_j d*, L_m = [S_j / d*, Q_j] where
    ``S_j = [[-1/rho_j, 0, x/rho_j], [0, -1/rho_j, y/rho_j]]`` and Q_j the rotational
    part of :func:`interaction_matrix`. Equal to ``interaction_matrix_pixels(uv,
    rho * d_star, K)``.
    """
    d_star = check_positive_scalar(d_star, "d_star")
    rho = as_finite_array(rho, "rho", (None,))
    return interaction_matrix_pixels(uv, rho * d_star, K)


def interaction_blocks_unchecked(xy: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """L_m of eq. 20 as blocks (n, 2, 6) of normalized points xy (n, 2) at depths Z (n,):
    block j holds the rows of x_j and y_j. Unchecked: for validated data (Z > 0) in
    inner loops."""
    x, y = xy[:, 0], xy[:, 1]
    inv_Z = 1.0 / Z
    L_m = np.zeros((x.shape[0], 2, 6))
    L_m[:, 0, 0] = L_m[:, 1, 1] = -inv_Z
    L_m[:, 0, 2], L_m[:, 1, 2] = x * inv_Z, y * inv_Z
    L_m[:, 0, 3], L_m[:, 0, 4], L_m[:, 0, 5] = x * y, -(1.0 + x * x), y
    L_m[:, 1, 3], L_m[:, 1, 4], L_m[:, 1, 5] = 1.0 + y * y, -x * y, -x
    return L_m


def interaction_matrix_pixels_unchecked(uv: np.ndarray, Z: np.ndarray,
                                        K: np.ndarray) -> np.ndarray:
    """L_p = A2 L_m (2n, 6) of pixels uv (n, 2) at depths Z (n,) (eq. 20), K (3, 3) the
    intrinsic matrix A. Unchecked: :func:`interaction_matrix_pixels` validates."""
    L_m = interaction_blocks_unchecked(pixels_to_normalized_unchecked(uv, K), Z)
    return (K[:2, :2] @ L_m).reshape(-1, 6)


def _points_and_depths(points, name: str, Z) -> tuple[np.ndarray, np.ndarray]:
    """Validated points (n, 2) and depths Z (n,) > 0."""
    points = as_points(points, name)
    Z = as_finite_array(Z, "Z", (None,))
    same_count(name, points, "Z", Z)
    return points, check_positive_depths(Z)
