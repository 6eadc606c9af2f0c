"""Rotations as theta*u vectors, and the Jacobian L_w of theta*u (docs/method.md sec. 5).

theta*u is the axis-angle vector of a rotation R, with theta in [0, pi] and u a unit
axis. ``R = exp([theta*u]_x)`` (Rodrigues). The planner's parameter Y = [t; theta*u]
uses the theta*u of R_DC (paper eq. 1, 17).

Rodrigues' formula and L_w^-1 are written once, in :func:`rotation_from_thetau_unchecked`
and :func:`L_w_inv_unchecked`: unchecked kernels for validated data in inner loops (the
planner, the reconstruction's refinement, the closed loop), which take one vector (3,) or
a batch (..., 3) of any norm. :func:`rotation_from_thetau` and :func:`L_w_inv` are their
validated wrappers.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import as_finite_array, check_rotation

# [w]_x = (w @ _CROSS).reshape(3, 3): the cross-product matrix as a linear map of w.
_CROSS = np.zeros((3, 3, 3))
_CROSS[0, 2, 1] = _CROSS[1, 0, 2] = _CROSS[2, 1, 0] = 1.0
_CROSS[0, 1, 2] = _CROSS[1, 2, 0] = _CROSS[2, 0, 1] = -1.0
_CROSS = _CROSS.reshape(3, 9)
# Below this angle (rad) the coefficients of _coefficients use their Taylor series; the
# closed forms lose digits there (theta - sin(theta) cancels), the series' error is theta^6.
_SERIES_BELOW_RAD = 1e-3


def skew(w) -> np.ndarray:
    """The cross-product matrix [w]_x (3, 3) of w (3,), with [w]_x v = w x v; a batch
    (..., 3) gives (..., 3, 3)."""
    w = np.asarray(w, dtype=float)
    return (w @ _CROSS).reshape(w.shape[:-1] + (3, 3))


def _sinc(x: float) -> float:
    """Unnormalized sinc, sin(x) / x, with sinc(0) = 1."""
    return float(np.sinc(x / np.pi))


def _closed_forms(theta, sin_theta, sin_half):
    """sin(theta) / theta, (1 - cos(theta)) / theta^2 = 2 sin^2(theta/2) / theta^2 and
    (theta - sin(theta)) / theta^3, for theta > 0 (floats or arrays)."""
    return (sin_theta / theta, 2.0 * (sin_half / theta) ** 2,
            (theta - sin_theta) / theta**3)


def _series(theta):
    """The Taylor series of :func:`_closed_forms` to theta^4 (floats or arrays)."""
    t2 = theta * theta
    return (1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0)


def _components(thetau):
    """x, y, z of theta*u: floats for one vector (3,), arrays (...) for a batch (..., 3).

    The kernels below then run on Python floats for one vector (an order of magnitude
    faster than numpy on 3 numbers: the planner calls them at every step) and on arrays
    for a batch, with the same formulas.
    """
    thetau = np.asarray(thetau, dtype=float)
    if thetau.ndim == 1:
        return thetau.tolist()
    return thetau[..., 0], thetau[..., 1], thetau[..., 2]


def _coefficients(x, y, z):
    """(a, b, c) = (sin(theta) / theta, (1 - cos(theta)) / theta^2, (theta - sin(theta)) /
    theta^3) of theta = |(x, y, z)|, accurate at every angle (the series near 0)."""
    if isinstance(x, float):
        theta = math.sqrt(x * x + y * y + z * z)
        if theta < _SERIES_BELOW_RAD:
            return _series(theta)
        return _closed_forms(theta, math.sin(theta), math.sin(0.5 * theta))
    theta = np.sqrt(x * x + y * y + z * z)
    small = theta < _SERIES_BELOW_RAD
    if not small.any():  # the usual batch: the closed forms alone
        return _closed_forms(theta, np.sin(theta), np.sin(0.5 * theta))
    safe = np.where(small, 1.0, theta)
    closed = _closed_forms(safe, np.sin(safe), np.sin(0.5 * safe))
    return tuple(np.where(small, series, value)
                 for series, value in zip(_series(theta), closed))


def _identity_plus(x, y, z, p, q) -> np.ndarray:
    """I + p W + q W^2 (3, 3), W = [(x, y, z)]_x (W^2 = w w^T - |w|^2 I); (..., 3, 3) for
    arrays."""
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    rows = ((1.0 - q * (yy + zz), q * xy - p * z, q * xz + p * y),
            (q * xy + p * z, 1.0 - q * (xx + zz), q * yz - p * x),
            (q * xz - p * y, q * yz + p * x, 1.0 - q * (xx + yy)))
    if isinstance(x, float):
        return np.array(rows)
    M = np.empty(np.shape(x) + (3, 3))
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            M[..., i, j] = entry
    return M


def rotation_from_thetau_unchecked(thetau) -> np.ndarray:
    """R = exp([theta*u]_x) = I + a W + b W^2 (Rodrigues; W = [theta*u]_x, a = sin(theta)
    / theta, b = (1 - cos(theta)) / theta^2), unchecked: for validated data in inner loops.

    thetau (3,) gives R (3, 3), a batch (..., 3) gives (..., 3, 3); any norm (the "long
    way round" configurations of a global plan exceed pi, the formula holds at every
    angle).
    """
    x, y, z = _components(thetau)
    a, b, _ = _coefficients(x, y, z)
    return _identity_plus(x, y, z, a, b)


def rotations_one_by_one(thetau) -> np.ndarray:
    """R (N, 3, 3) of a batch thetau (N, 3): :func:`rotation_from_thetau_unchecked` of each
    row alone, bit for bit, in one batch. Its batch form differs from it in the last bit now
    and then (numpy's sine is not libm's, numpy's square not Python's pow): here each row's
    coefficients are the one-vector kernel's, on Python floats, and only the matrix is
    assembled on arrays (the same arithmetic)."""
    thetau = np.asarray(thetau, dtype=float).reshape(-1, 3)
    a, b = np.array([_coefficients(*row)[:2] for row in thetau.tolist()]).reshape(-1, 2).T
    return _identity_plus(thetau[:, 0], thetau[:, 1], thetau[:, 2], a, b)


def L_w_inv_unchecked(thetau) -> np.ndarray:
    """L_w^-1 = I - b W + c W^2 (W = [theta*u]_x, b = (1 - cos(theta)) / theta^2, c =
    (theta - sin(theta)) / theta^3; the right Jacobian of SO(3)), unchecked: for validated
    data in inner loops.

    The same matrix as docs/method.md sec. 5's I - (theta/2) sinc^2(theta/2) [u]_x +
    (1 - sinc(theta)) [u]_x^2. thetau (3,) gives (3, 3), a batch (..., 3) gives (..., 3, 3).
    """
    x, y, z = _components(thetau)
    _, b, c = _coefficients(x, y, z)
    return _identity_plus(x, y, z, -b, c)


def rotation_from_thetau(thetau) -> np.ndarray:
    """Rotation matrix R = exp([theta*u]_x) of a theta*u vector (3,) (Rodrigues).

    >>> R = rotation_from_thetau([0.0, 0.0, np.pi / 2])
    >>> np.allclose(R @ [1, 0, 0], [0, 1, 0])
    True
    """
    return rotation_from_thetau_unchecked(as_finite_array(thetau, "thetau", (3,)))


def thetau_from_rotation(R) -> np.ndarray:
    """theta*u vector (3,) of a rotation matrix (3, 3), with theta in [0, pi].

    Accurate at theta = 0 and near theta = pi, where the antisymmetric part of R
    vanishes and the axis is read from the symmetric part instead. At exactly pi the
    sign of u is arbitrary (both give the same rotation).

    Raises ValueError when ``R`` is not a rotation matrix.
    """
    return thetau_from_rotation_unchecked(check_rotation(R))


def thetau_from_rotation_unchecked(R) -> np.ndarray:
    """:func:`thetau_from_rotation` of a rotation matrix R (3, 3) known to be one
    (unchecked: for inner loops)."""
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
    return L_w_inv_unchecked(as_finite_array(thetau, "thetau", (3,)))


def rotation_angle_between(R_a, R_b) -> np.ndarray:
    """Angles (N,) of R_a^T R_b for rotation stacks (N, 3, 3) (or one R_b (3, 3))."""
    cos = (np.einsum("nij,...ij->n", R_a, R_b) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))
