"""Control laws: the trajectory-tracking law of sec. 5 and classic IBVS baselines.

All laws return the camera twist T_c = [v; w] (m/s, rad/s), expressed in the camera
frame C, from pixel features s (n, 2). L is the pixel interaction matrix of eq. 20.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_points, same_count
from .interaction import interaction_matrix_pixels, interaction_matrix_rho

IBVS_LAWS = ("current", "desired", "mean")


def tracking_law(s, s_star, s_star_dot, rho_star, d_star_est_m, K, lambda_per_s) -> np.ndarray:
    """T_c (6,) tracking s*(t): T_c = -lambda L^+ (s - s*) + L^+ ds*/dt (sec. 5).

    L = L_p(s*(t), rho*(t), d*_est) is the model taken on the desired trajectory (the
    task function e = L^+ (s - s*(t)) with de/dt = -lambda e). After the end of the path,
    ds*/dt = 0 and this is classic IBVS with L at the desired features.

    Args:
        s, s_star, s_star_dot: (n, 2) current features, desired features (pixels) and
            their time derivative (pixels/s).
        rho_star: (n,) desired depth ratios Z_j / d*; d_star_est_m the estimate of d*.
        K: (3, 3) intrinsics; lambda_per_s the gain (1/s, > 0).
    """
    s, s_star, s_star_dot = _features(s=s, s_star=s_star, s_star_dot=s_star_dot)
    L_pinv = np.linalg.pinv(interaction_matrix_rho(s_star, rho_star, d_star_est_m, K))
    return L_pinv @ (-_gain(lambda_per_s) * (s - s_star).ravel() + s_star_dot.ravel())


def ibvs_law(s, s_star, Z, Z_star, K, lambda_per_s, law: str = "current") -> np.ndarray:
    """Classic IBVS T_c = -lambda L^+ (s - s*) with L at the current features and depths
    Z (``"current"``), at the desired ones Z* (``"desired"``), or their mean (``"mean"``).
    """
    s, s_star = _features(s=s, s_star=s_star)
    if law not in IBVS_LAWS:
        raise ValueError(f"law must be one of {IBVS_LAWS}, got {law!r}")
    if law == "current":
        L = interaction_matrix_pixels(s, Z, K)
    elif law == "desired":
        L = interaction_matrix_pixels(s_star, Z_star, K)
    else:
        L = 0.5 * (interaction_matrix_pixels(s, Z, K) + interaction_matrix_pixels(s_star, Z_star, K))
    return -_gain(lambda_per_s) * np.linalg.pinv(L) @ (s - s_star).ravel()


def _features(**arrays) -> list[np.ndarray]:
    checked = [as_points(value, name) for name, value in arrays.items()]
    names = list(arrays)
    for name, array in zip(names[1:], checked[1:]):
        same_count(names[0], checked[0], name, array)
    return checked


def _gain(lambda_per_s: float) -> float:
    if not (np.isfinite(lambda_per_s) and lambda_per_s > 0):
        raise ValueError(f"lambda_per_s must be a finite gain > 0, got {lambda_per_s}")
    return float(lambda_per_s)
