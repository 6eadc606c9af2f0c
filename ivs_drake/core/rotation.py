"""Rotations as theta*u vectors, and the Jacobian L_w of theta*u (docs/method.md sec. 5).

theta*u is the axis-angle vector of a rotation R, with theta in [0, pi] and u a unit
axis. ``R = exp([theta*u]_x)`` (Rodrigues). The planner's parameter Y = [t; theta*u]
uses the theta*u of R_DC (paper eq. 1, 17).
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite_array, check_rotation


def skew(w) -> np.ndarray:
    """The (3, 3) cross-product matrix [w]_x, with [w]_x v = w x v."""
    w = np.asarray(w, dtype=float)
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _sinc(x: float) -> float:
    """Unnormalized sinc, sin(x) / x, with sinc(0) = 1."""
    return float(np.sinc(x / np.pi))


def rotation_from_thetau(thetau) -> np.ndarray:
    """Rotation matrix R = exp([theta*u]_x) of a theta*u vector (3,) (Rodrigues).

    >>> R = rotation_from_thetau([0.0, 0.0, np.pi / 2])
    >>> np.allclose(R @ [1, 0, 0], [0, 1, 0])
    True
    """
    thetau = as_finite_array(thetau, "thetau", (3,))
    theta = float(np.linalg.norm(thetau))
    W = skew(thetau)
    # sin(theta)/theta and (1 - cos(theta))/theta^2 = sinc^2(theta/2) / 2, stable at 0.
    return np.eye(3) + _sinc(theta) * W + 0.5 * _sinc(theta / 2) ** 2 * (W @ W)


def thetau_from_rotation(R) -> np.ndarray:
    """theta*u vector (3,) of a rotation matrix (3, 3), with theta in [0, pi].

    Accurate at theta = 0 and near theta = pi, where the antisymmetric part of R
    vanishes and the axis is read from the symmetric part instead. At exactly pi the
    sign of u is arbitrary (both give the same rotation).

    Raises ValueError when ``R`` is not a rotation matrix.
    """
    R = check_rotation(R)
    cos_theta = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    a = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0  # sin(t) u
    sin_theta = float(np.linalg.norm(a))
    theta = float(np.arctan2(sin_theta, cos_theta))
    if cos_theta > -0.5:
        # Away from pi, sin(theta) u / sinc(theta) is exact and stable (also at 0).
        return a / _sinc(theta)
    # Near pi: R + R^T - 2 cos(t) I = 2 (1 - cos(t)) u u^T; take its largest column.
    B = (R + R.T) / 2.0 - cos_theta * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    u = B[:, k] / np.sqrt(B[k, k])
    u /= np.linalg.norm(u)
    if np.dot(u, a) < 0:  # orient u with sin(theta) u (meaningful for theta < pi)
        u = -u
    return theta * u


def L_w(thetau) -> np.ndarray:
    """The (3, 3) Jacobian of theta*u: d(theta*u)/dt = L_w w (docs/method.md sec. 5).

    For dR_DC/dt = R_DC [w]_x (w the angular velocity of C expressed in C):
    ``L_w = I + (theta/2) [u]_x + (1 - sinc(theta) / sinc^2(theta/2)) [u]_x^2``.
    Singular at theta = 2 pi only, so regular on [0, pi].
    """
    thetau = as_finite_array(thetau, "thetau", (3,))
    theta = float(np.linalg.norm(thetau))
    if theta < 1e-12:
        return np.eye(3)
    U = skew(thetau / theta)
    return np.eye(3) + 0.5 * theta * U + (1.0 - _sinc(theta) / _sinc(theta / 2) ** 2) * (U @ U)


def L_w_inv(thetau) -> np.ndarray:
    """The (3, 3) inverse of :func:`L_w` (docs/method.md sec. 5):

    ``L_w^-1 = I - (theta/2) sinc^2(theta/2) [u]_x + (1 - sinc(theta)) [u]_x^2``.
    """
    thetau = as_finite_array(thetau, "thetau", (3,))
    theta = float(np.linalg.norm(thetau))
    if theta < 1e-12:
        return np.eye(3)
    U = skew(thetau / theta)
    return np.eye(3) - 0.5 * theta * _sinc(theta / 2) ** 2 * U + (1.0 - _sinc(theta)) * (U @ U)
