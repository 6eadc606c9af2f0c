"""The bundle adjustment of a scaled Euclidean reconstruction (docs/method.md sec. 9.2).

A model is (R_DC, t, n*, kappa, m*): the rotation R_DC and the scaled translation t = p_DC /
d* of the current camera C in the desired one D, the unit normal n* of the reference plane
Pi in D, kappa (n,) the k_j = d_j / Z*_j of eq. 16 (0 on Pi) and m* (n, 3) the desired
marks in normalized homogeneous coordinates. :func:`refine` adjusts it in the scaled space
on the pixel reprojection error of eq. 15 in both images (scipy's leastsq, analytic
Jacobian: :func:`bundle`); :func:`best_refined` refines the candidate decompositions of a
homography and keeps the best (:func:`ivs_drake.core.reconstruction.reconstruct`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import leastsq

from .prediction import project_eq15_unchecked
from .rotation import L_w_inv_unchecked, rotation_from_thetau_unchecked

#: A refined model whose images match the measured ones within this RMS distance (pixels,
#: over the 2n points of both images) is exact: eq. 15's round-off in double precision is
#: about 1e-13 px, any centroid noise orders of magnitude more (:func:`best_refined`).
EXACT_RMS_PX = 1e-9


def model_depths(model, K) -> np.ndarray:
    """Z*_j / d* and Z_j / d* (2n,) of a model (R_DC, t, n*, kappa, m*_h)."""
    R_DC, t, n_star, kappa, m_star = model
    rho_star = 1.0 / (m_star @ n_star - kappa)
    return np.concatenate([rho_star, project_eq15_unchecked(R_DC, t, m_star, n_star, kappa, K)[1]
                           * rho_star])


def model_residuals(model, uv_star, uv, K) -> np.ndarray:
    """Pixel residuals (4n,) of the model: desired image, then current image (eq. 15)."""
    R_DC, t, n_star, kappa, m_star = model
    uv_model = project_eq15_unchecked(R_DC, t, m_star, n_star, kappa, K)[0]
    uv_star_model = m_star[:, :2] @ K[:2, :2].T + K[:2, 2]
    return np.concatenate([(uv_star_model - uv_star).ravel(), (uv_model - uv).ravel()])


def best_refined(models, uv_star, uv, off, K, max_nfev):
    """The refined model (:func:`refine`) with the smallest reprojection error, among those
    in front of both cameras (among all when none is: reprojection ignores the sign of
    depths).

    The models are refined in the order of their unrefined error; one in front of both
    cameras whose refined images match both measured ones within EXACT_RMS_PX is chosen
    without refining the others, which could at best tie it within round-off (exact
    images: ideal mode without noise, where the other decomposition's refinement would
    cost dozens of iterations for an error of pixels). With noisy images no model is that
    close: all are refined.
    """
    def cost(model):
        return np.sum(model_residuals(model, uv_star, uv, K) ** 2)

    exact_cost = 2 * len(uv) * EXACT_RMS_PX**2  # the RMS over the 2n image points
    refined = [None] * len(models)  # (cost, in front, model), in the models' order
    for i in sorted(range(len(models)), key=lambda i: cost(models[i])):
        model = refine(models[i], uv_star, uv, off, K, max_nfev)
        refined[i] = (cost(model), bool(np.all(model_depths(model, K) > 0)), model)
        if refined[i][0] <= exact_cost and refined[i][1]:
            return model
    in_front = [entry for entry in refined if entry[1]] or refined
    return min(in_front, key=lambda entry: entry[0])[2]  # the first smallest, as argmin


def refine(model0, uv_star, uv, off, K, max_nfev):
    """Bundle adjustment in the scaled space on the pixel residuals of eq. 15 (unknowns:
    :func:`bundle`)."""
    x0, unpack, jacobian = bundle(model0, off, K)
    x = leastsq(lambda x: model_residuals(unpack(x), uv_star, uv, K), x0, Dfun=jacobian,
                ftol=1e-8, xtol=1e-8, gtol=1e-8, maxfev=max_nfev, full_output=True)[0]
    return unpack(x)


def bundle(model0, off, K):
    """(x0, unpack, jacobian) of the bundle adjustment around model0.

    Unknowns x: a rotation increment dr (R_DC = R0 exp([dr]_x)), t, a tangent increment
    dn of n* (n* = unit(n0 + E dn)), the k_j of the off-plane marks, the desired m*_j.
    Current mark: P_j = R_DC^T (m*_j - c_j t), c_j = n*^T m*_j - k_j = 1 / rho*_j.
    unpack(x) is the model (R_DC, t, n*, kappa, m*_h); jacobian(x) (4n, len(x)) that of
    :func:`model_residuals` (desired image, then current image, pixels).

    The solver evaluates the residuals, then the Jacobian, at the same x: unpack keeps its
    last model (and |n0 + E dn|) for the Jacobian to reuse, and the desired-image block of
    the Jacobian (A2 on each m*_j, constant) is filled once.
    """
    R0, t0, n0, kappa0, m_star0 = model0
    n, n_off = m_star0.shape[0], off.size
    E = np.linalg.svd(n0[None, :])[2][1:].T  # (3, 2) tangent basis at n0
    A2 = K[:2, :2]
    eye3 = np.eye(3)

    cols = 8 + n_off + 2 * np.arange(n)  # column of x*_j (y*_j: + 1)
    rows = np.arange(n)
    n_x = 8 + n_off + 2 * n
    J_desired = np.zeros((2 * n, 2, n_x))  # the residuals' Jacobian, desired image filled
    J_desired[rows, :, cols], J_desired[rows, :, cols + 1] = A2[:, 0], A2[:, 1]
    # flat indices in J of d(uv_j)/dk_j (n_off, 2) and of d(uv_j)/d(x*_j, y*_j) (n, 2, 2)
    at_kappa = ((n + off[:, None]) * 2 + np.arange(2)) * n_x + 8 + np.arange(n_off)[:, None]
    at_m_star = (((n + rows[:, None, None]) * 2 + np.arange(2)[:, None]) * n_x
                 + cols[:, None, None] + np.arange(2))
    last = {"x": None}

    def unpack(x):
        if last["x"] is not None and np.array_equal(x, last["x"]):
            return last["model"]
        x = x.copy()  # the model keeps views of it (the solver may reuse its buffer)
        kappa = np.zeros(n)
        kappa[off] = x[8:8 + n_off]
        n_raw = n0 + E @ x[6:8]
        n_norm = math.sqrt(n_raw.dot(n_raw))  # np.linalg.norm's, bit for bit
        m_star = np.ones((n, 3))
        m_star[:, :2] = x[8 + n_off:].reshape(n, 2)
        model = (R0 @ rotation_from_thetau_unchecked(x[:3]), x[3:6], n_raw / n_norm, kappa,
                 m_star)
        last.update(x=x, model=model, n_norm=n_norm)
        return model

    def jacobian(x):
        R, t, n_star, kappa, m_star = unpack(x)
        c = m_star @ n_star - kappa
        P = (m_star - c[:, None] * t) @ R  # rows R^T (m*_j - c_j t)
        inv_z = 1.0 / P[:, 2]
        proj = np.zeros((n, 2, 3))  # d uv_j / d P_j = A2 d(x/z, y/z)/dP
        proj[:, :, :2] = A2 * inv_z[:, None, None]
        proj[:, :, 2] = -(P[:, :2] * inv_z[:, None] ** 2) @ A2.T
        dn = (eye3 - np.outer(n_star, n_star)) @ E / last["n_norm"]
        Rt_t = R.T @ t
        cross_P = np.zeros((n, 3, 3))  # [P_j]_x
        cross_P[:, 0, 1], cross_P[:, 0, 2], cross_P[:, 1, 2] = -P[:, 2], P[:, 1], -P[:, 0]
        cross_P -= cross_P.transpose(0, 2, 1)
        J = J_desired.copy()
        J[n:, :, :3] = proj @ cross_P @ L_w_inv_unchecked(x[:3])  # dP_j/dr = [P_j]_x J_r(dr)
        J[n:, :, 3:6] = -c[:, None, None] * (proj @ R.T)  # dP_j/dt = -c_j R^T
        J[n:, :, 6:8] = -(proj @ Rt_t)[:, :, None] * (m_star @ dn)[:, None, :]
        np.put(J, at_kappa, proj[off] @ Rt_t)  # dP_j/dk_j = R^T t
        dP_dm = R.T @ (eye3 - np.outer(t, n_star))[:, :2]  # dP_j/d(x*_j, y*_j)
        np.put(J, at_m_star, proj @ dP_dm)  # (n, 2, 2)
        return J.reshape(4 * n, n_x)

    x0 = np.concatenate([np.zeros(3), t0, np.zeros(2), kappa0[off], m_star0[:, :2].ravel()])
    return x0, unpack, jacobian
