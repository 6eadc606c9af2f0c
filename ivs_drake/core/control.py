"""Control laws: the trajectory-tracking law of sec. 5 and the baselines (classic IBVS,
and PBVS from the scaled reconstruction of sec. 3.1).

All laws return the camera twist T_c = [v; w] (m/s, rad/s), expressed in the camera
frame C. The image laws take pixel features s (n, 2); L is the pixel interaction matrix
of eq. 20.
"""

from __future__ import annotations

import numpy as np

from ._checks import (
    as_finite_array,
    as_points,
    check_positive_depths,
    check_positive_scalar,
    check_rotation,
    same_count,
)
from .camera import check_intrinsic_matrix
from .interaction import interaction_matrix_pixels_unchecked
from .reconstruction import Reconstruction, reconstruct
from .rotation import thetau_from_rotation

IBVS_LAWS = ("current", "desired", "mean")


def tracking_law(s, s_star, s_star_dot, rho_star, d_star_est_m, K, lambda_per_s) -> np.ndarray:
    """T_c (6,) tracking s*(t): T_c = -lambda L^+ (s - s*) + L^+ ds*/dt (sec. 5).

    L = L_p(s*(t), rho*(t), d*_est) is the model taken on the desired trajectory (the
    task function e = L^+ (s - s*(t)) with de/dt = -lambda e). After the end of the path,
    ds*/dt = 0 and this is classic IBVS with L at the desired features.

    Args:
        s, s_star, s_star_dot: (n, 2) current features, desired features (pixels) and
            their time derivative (pixels/s).
        rho_star: (n,) desired depth ratios Z_j / d* (> 0); d_star_est_m the estimate of
            d* (m, > 0).
        K: (3, 3) intrinsics; lambda_per_s the gain (1/s, > 0).
    """
    s, s_star, s_star_dot = _features(s=s, s_star=s_star, s_star_dot=s_star_dot)
    rho_star = as_finite_array(rho_star, "rho_star", (s.shape[0],))
    d_star_est_m = check_positive_scalar(d_star_est_m, "d_star_est_m")
    check_positive_depths(rho_star * d_star_est_m, "Z = rho_star d*")
    return tracking_law_unchecked(s, s_star, s_star_dot, rho_star, d_star_est_m,
                                  check_intrinsic_matrix(K),
                                  check_positive_scalar(lambda_per_s, "lambda_per_s"))


def tracking_law_unchecked(s, s_star, s_star_dot, rho_star, d_star_est_m: float,
                           K: np.ndarray, lambda_per_s: float,
                           models: InteractionModels | None = None) -> np.ndarray:
    """:func:`tracking_law` of validated arrays (rho_star > 0, d_star_est_m > 0 and
    lambda_per_s > 0 floats, K checked): for the loops, at every video frame. ``models``
    (built with the same K) may hold L^+ at this reference, prepared before the run."""
    e = -lambda_per_s * (s - s_star).ravel() + s_star_dot.ravel()
    Z_star = rho_star * d_star_est_m
    if models is not None:
        return models.pinv_times(s_star, Z_star, e)
    return _pinv_times(interaction_matrix_pixels_unchecked(s_star, Z_star, K), e)


def ibvs_law(s, s_star, Z, Z_star, K, lambda_per_s, law: str = "current") -> np.ndarray:
    """Classic IBVS T_c = -lambda L^+ (s - s*) with L at the current features and depths
    Z (``"current"``), at the desired ones Z* (``"desired"``), or their mean (``"mean"``).
    """
    s, s_star = _features(s=s, s_star=s_star)
    if law not in IBVS_LAWS:
        raise ValueError(f"law must be one of {IBVS_LAWS}, got {law!r}")
    for name, depths in (("Z", Z), ("Z_star", Z_star)):
        check_positive_depths(as_finite_array(depths, name, (s.shape[0],)), name)
    return ibvs_law_unchecked(s, s_star, np.asarray(Z, dtype=float),
                              np.asarray(Z_star, dtype=float), check_intrinsic_matrix(K),
                              check_positive_scalar(lambda_per_s, "lambda_per_s"), law)


def ibvs_law_unchecked(s, s_star, Z, Z_star, K: np.ndarray, lambda_per_s: float,
                       law: str, models: InteractionModels | None = None) -> np.ndarray:
    """:func:`ibvs_law` of validated arrays (depths > 0, a lambda_per_s > 0 float, K
    checked, law one of IBVS_LAWS): for the loops, at every video frame. ``models``
    (built with the same K) may hold the "desired" law's L^+, prepared before the run."""
    if law == "current":
        L = interaction_matrix_pixels_unchecked(s, Z, K)
    elif law == "desired":
        if models is not None:
            return -lambda_per_s * models.pinv_times(s_star, Z_star, (s - s_star).ravel())
        L = interaction_matrix_pixels_unchecked(s_star, Z_star, K)
    else:
        L = 0.5 * (interaction_matrix_pixels_unchecked(s, Z, K)
                   + interaction_matrix_pixels_unchecked(s_star, Z_star, K))
    return -lambda_per_s * _pinv_times(L, (s - s_star).ravel())


def pbvs_law(R_DC, t, d_star_est_m, lambda_per_s) -> np.ndarray:
    """Position-based visual servoing T_c (6,) to the desired camera frame D.

    The c*Tc variant of Chaumette & Hutchinson (2006): the error is
    e = (p_DC, theta*u), the position of C in D (estimated as d*_est t, t = p_DC / d*
    from the reconstruction, eq. 12) and the theta*u of R_DC. The law

        v = -lambda R_DC^T p_DC = -lambda d*_est R_DC^T t,     w = -lambda theta*u

    Derivation (docs/method.md sec. 2: T_c = [v; w] in C, dR_DC/dt = R_DC [w]_x,
    dp_DC/dt = R_DC v): imposing dp_DC/dt = -lambda p_DC gives R_DC v = -lambda p_DC,
    the first line. Imposing d(theta*u)/dt = L_w w = -lambda theta*u gives
    w = -lambda L_w^-1 theta*u = -lambda theta*u, since [u]_x u = 0 makes
    L_w theta*u = theta*u (:func:`ivs_drake.core.rotation.L_w`). Hence, in continuous
    time, p_DC(t) = exp(-lambda t) p_DC(0): the camera centre goes to D's origin on a
    straight line, theta(t) = exp(-lambda t) theta(0) about the fixed axis u, both
    exponentially. A wrong d*_est only scales the translation's rate (d*_est / d*), not
    its direction. Held over a video period T (the ideal loop), theta still decays exactly
    as (1 - lambda T)^k, but w turns the direction of v about u during each period: the
    centre bends off the line by at most about theta_0 lambda T / 4 of the initial
    distance (first order; tests/drake/test_pbvs.py measured 0.5 % for theta_0 = 0.32 rad,
    lambda T = 0.2, bound 1.6 %).

    Args:
        R_DC: (3, 3) rotation of C in D; t: (3,) p_DC / d* (units of d*).
        d_star_est_m: the estimate of d* (m, > 0); lambda_per_s the gain (1/s, > 0).
    """
    R_DC = check_rotation(R_DC, "R_DC")
    t = as_finite_array(t, "t", (3,))
    d_star_est_m = check_positive_scalar(d_star_est_m, "d_star_est_m")
    gain = check_positive_scalar(lambda_per_s, "lambda_per_s")
    return np.concatenate([-gain * d_star_est_m * (R_DC.T @ t),
                           -gain * thetau_from_rotation(R_DC)])


def pbvs_from_images(s, s_star, K, plane_idx, d_star_est_m, lambda_per_s, *, refine=True,
                     n_star_prior=(0.0, 0.0, 1.0), X_DC_prior=None
                     ) -> tuple[np.ndarray, Reconstruction]:
    """(T_c (6,), reconstruction): :func:`pbvs_law` on the pose reconstructed from the
    desired image s* and the current image s (sec. 3.1, :func:`reconstruct`).

    Args:
        s, s_star: (n, 2) current and desired features (pixels); K (3, 3) intrinsics;
            plane_idx the marks on the reference plane Pi.
        refine: run reconstruct's bundle adjustment. Measured on the ``paper`` scenario
            (11 marks, initial pose): without noise both are exact (rotation 5e-13 deg,
            position 1e-7 m), unrefined 2.9 ms and refined 16 ms a frame; with 0.5 px of
            noise the rotation error is 5.9 deg median (13 max) unrefined, 0.74 (2.1)
            refined, the position error 60 mm (175) and 9 mm (27). Refined by default: it
            fits the 40 ms video period and extracted features are never exact.
        n_star_prior: normal given to reconstruct for a pure rotation (t = 0 near the goal,
            where the images cannot give n*). PBVS uses only R_DC and t, so any rough
            normal does; the default is the optical axis of D. With every mark on Pi it
            also chooses between the homography's two decompositions when X_DC_prior
            does not (the nearer one wins).
        X_DC_prior: (4, 4) the camera displacement C in D the robot measures (its
            kinematics), or None: chooses the decomposition of a planar homography
            (:func:`.planar_choice.choose_planar`).

    Raises:
        ValueError: bad input, or the reconstruction failed (see :func:`reconstruct`).
    """
    recon = reconstruct(s_star, s, K, plane_idx=plane_idx, n_star_prior=n_star_prior,
                        refine=refine, X_DC_prior=X_DC_prior)
    return pbvs_law(recon.R_DC, recon.t, d_star_est_m, lambda_per_s), recon


def _features(**arrays) -> list[np.ndarray]:
    checked = [as_points(value, name) for name, value in arrays.items()]
    names = list(arrays)
    for name, array in zip(names[1:], checked[1:]):
        same_count(names[0], checked[0], name, array)
    return checked


def _pinv_times(L: np.ndarray, e: np.ndarray) -> np.ndarray:
    """L^+ e, as ``np.linalg.pinv(L) @ e`` (its cut-off: singular values below 1e-15 times
    the largest are dropped) without forming L^+: one SVD, half the time of pinv."""
    return _apply_pinv(_pinv_factors(L), e)


def _pinv_factors(L: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(U, 1 / sigma, V^T) of L (..., m, k) = U diag(sigma) V^T, the inverse singular
    values cut as np.linalg.pinv cuts them (0 below 1e-15 times the largest). A stack of
    matrices gets one SVD call (numpy runs LAPACK on each: the factors of each matrix bit
    for bit as alone)."""
    U, sigma, Vt = np.linalg.svd(L, full_matrices=False)
    inverse = np.divide(1.0, sigma, out=np.zeros_like(sigma),
                        where=sigma > 1e-15 * sigma[..., :1])
    return U, inverse, Vt


def _apply_pinv(factors, e: np.ndarray) -> np.ndarray:
    """L^+ e = V diag(1 / sigma) U^T e from one matrix's :func:`_pinv_factors`."""
    U, inverse, Vt = factors
    return Vt.T @ (inverse * (U.T @ e))


class InteractionModels:
    """L_p(uv, Z)^+ (eq. 20, pixels) at image points known before a run, factored once.

    The tracking law of sec. 5 takes L at the desired trajectory, s*(t) and
    Z*(t) = rho*(t) d*_est, so its model at every video frame is known when the plan is
    made; classic IBVS with L at the desired image uses one constant model.
    :meth:`prepare` computes the interaction matrices of all of them and their SVDs in
    one batched call each, and :meth:`pinv_times` then costs two small products a frame.
    The twist is bit for bit what :func:`_pinv_times` computes from scratch.

    Args:
        K: (3, 3) the model intrinsics (checked by the caller).
    """

    def __init__(self, K: np.ndarray):
        self.K = K
        self._factors: dict[bytes, tuple] = {}

    @staticmethod
    def _key(uv: np.ndarray, Z: np.ndarray) -> bytes:
        return uv.tobytes() + Z.tobytes()

    def prepare(self, uv, Z) -> None:
        """Factor L_p at the N images uv (N, n, 2) (pixels) with depths Z (N, n) (> 0,
        metres; validated arrays)."""
        uv, Z = np.asarray(uv, dtype=float), np.asarray(Z, dtype=float)
        N, n = Z.shape
        L = interaction_matrix_pixels_unchecked(uv.reshape(N * n, 2), Z.ravel(), self.K)
        U, inverse, Vt = _pinv_factors(L.reshape(N, 2 * n, 6))
        for k in range(N):
            self._factors[self._key(uv[k], Z[k])] = (U[k], inverse[k], Vt[k])

    def pinv_times(self, uv: np.ndarray, Z: np.ndarray, e: np.ndarray) -> np.ndarray:
        """L_p(uv, Z)^+ e: from the prepared factors when (uv, Z) is one of the prepared
        images, else computed now (and not kept). uv (n, 2), Z (n,), e (2n,)."""
        factors = self._factors.get(self._key(uv, Z))
        if factors is None:
            return _pinv_times(interaction_matrix_pixels_unchecked(uv, Z, self.K), e)
        return _apply_pinv(factors, e)

