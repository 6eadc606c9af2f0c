"""Where the global stage's configurations come from (:mod:`.global_planner`, step 1):
random samples, most of them pointing the camera at the target, and the aim that turns a
step of the search toward the marks.

Y = [t; theta*u] as everywhere in the planner (t = p_DC / d*, theta*u of R_DC); a rotation
has two forms, theta*u and (theta - 2 pi) u, the same pose turned either way round.
"""

from __future__ import annotations

import numpy as np

from .path_constraints import PathConstraints
from .rotation import (
    rotations_one_by_one,
    thetau_from_rotation_unchecked,
)


def other_form(Y) -> np.ndarray:
    """The same pose with the rotation taken the other way: theta*u -> (theta - 2 pi) u."""
    Y = np.asarray(Y, dtype=float).copy()
    theta = np.linalg.norm(Y[3:])
    if theta > 1e-9:
        Y[3:] *= (theta - 2 * np.pi) / theta
    return Y


class Sampler:
    """Random configurations Y (:mod:`.global_planner`'s docstring, step 1)."""

    def __init__(self, rng, lo, hi, centroid, look_at_fraction: float,
                 look_at_tilt_deg: float):
        self.rng, self.lo, self.hi, self.centroid = rng, lo, hi, centroid
        self.look_at_fraction, self.look_at_tilt_deg = look_at_fraction, look_at_tilt_deg

    def __call__(self) -> np.ndarray:
        rng = self.rng
        t = rng.uniform(self.lo, self.hi)
        if rng.random() < self.look_at_fraction:
            thetau = thetau_from_rotation_unchecked(self._looking_at(t))
        else:
            thetau = random_thetau(rng)
        theta = np.linalg.norm(thetau)
        if theta > 1e-9 and rng.random() < 0.5:  # the other form of the same rotation
            thetau = thetau * (theta - 2 * np.pi) / theta
        return np.concatenate([t, thetau])

    def _looking_at(self, t) -> np.ndarray:
        """R_DC whose optical axis (+z) points from t at the target within the tilt cone,
        rolled uniformly about it."""
        rng = self.rng
        z = self.centroid - t
        z = z / np.linalg.norm(z) if np.linalg.norm(z) > 1e-9 else np.array([0.0, 0.0, 1.0])
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = cross(helper, z)
        x /= np.linalg.norm(x)
        y = cross(z, x)
        cos_tilt = rng.uniform(np.cos(np.radians(self.look_at_tilt_deg)), 1.0)
        azimuth, roll = rng.uniform(-np.pi, np.pi, size=2)
        sin_tilt = np.sqrt(1.0 - cos_tilt**2)
        axis = cos_tilt * z + sin_tilt * (np.cos(azimuth) * x + np.sin(azimuth) * y)
        x = cross(helper if abs(axis @ helper) < 0.9 else z, axis)
        x /= np.linalg.norm(x)
        y = cross(axis, x)
        c, s = np.cos(roll), np.sin(roll)
        return np.column_stack([c * x + s * y, -s * x + c * y, axis])


class Aim:
    """Pan and tilt of a configuration that centre the reconstructed marks' image (module
    docstring, step 1): where the marks' bounding box is off the image's centre, the camera
    turns about its centre so that the box's centre moves to the image's."""

    #: Turns made per configuration (each corrects the perspective error of the one before).
    PASSES = 3

    def __init__(self, constraints: PathConstraints):
        self.P = constraints.target_points()  # (n, 3) X_j / d* in D
        K = constraints.K
        self.K_inv = np.linalg.inv(K)
        self.centre = self.K_inv @ np.array([constraints.p.width_px / 2,
                                             constraints.p.height_px / 2, 1.0])
        self.centre /= np.linalg.norm(self.centre)
        self.K = K

    def __call__(self, Y) -> np.ndarray:
        """Y (6,) with R_DC turned by the least rotation that brings the direction of the
        marks' bounding-box centre onto the image centre's (PASSES times); Y itself when a
        mark is behind the camera. theta*u in the form nearest Y's (:meth:`many`)."""
        return self.many(Y[None])[0]

    def many(self, Y) -> np.ndarray:
        """:meth:`__call__` of each configuration of Y (N, 6), in one batch: each row gets,
        bit for bit, what it gets alone (its rotations by rotations_one_by_one, its norms
        and dot products as sums over a last axis of three)."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        R = rotations_one_by_one(Y[:, 3:])
        turning = np.ones(len(Y), dtype=bool)   # rows still turned by the passes
        behind = np.zeros(len(Y), dtype=bool)   # rows with a mark behind the camera: kept
        for _ in range(self.PASSES):
            rows = np.flatnonzero(turning)
            X_C = np.matmul(self.P - Y[rows, None, :3], R[rows])  # R_DC^T (X_D - p_DC)
            out = (X_C[:, :, 2] <= 1e-9).any(axis=1)
            behind[rows[out]], turning[rows[out]] = True, False
            rows, X_C = rows[~out], X_C[~out]
            uv = np.matmul(X_C / X_C[:, :, 2:], self.K.T)
            box = 0.5 * (uv.min(axis=1) + uv.max(axis=1))
            d = np.matmul(self.K_inv, np.column_stack([box[:, :2], np.ones(len(rows))])[
                :, :, None])[:, :, 0]
            d /= np.sqrt((d * d).sum(axis=1))[:, None]
            c = self.centre
            axis = np.column_stack([c[1] * d[:, 2] - c[2] * d[:, 1],  # cross(centre, d)
                                    c[2] * d[:, 0] - c[0] * d[:, 2],
                                    c[0] * d[:, 1] - c[1] * d[:, 0]])
            sin = np.sqrt((axis * axis).sum(axis=1))
            aligned = sin < 1e-12
            turning[rows[aligned]] = False
            rows, d, axis, sin = rows[~aligned], d[~aligned], axis[~aligned], sin[~aligned]
            angle = np.arctan2(sin, (c * d).sum(axis=1))
            R[rows] = np.matmul(R[rows], rotations_one_by_one(axis * (angle / sin)[:, None]))
            if not turning.any():
                break
        aimed = np.flatnonzero(~behind)
        thetau = np.array([thetau_from_rotation_unchecked(R[k]) for k in aimed]).reshape(-1, 3)
        theta = np.sqrt((thetau * thetau).sum(axis=1))
        other = np.where((theta > 1e-9)[:, None], thetau * ((theta - 2 * np.pi) / np.where(
            theta > 1e-9, theta, 1.0))[:, None], thetau)
        here = Y[aimed, 3:]
        other_nearer = (np.sqrt(((other - here) ** 2).sum(axis=1))
                        < np.sqrt(((thetau - here) ** 2).sum(axis=1)))
        out = Y.copy()
        out[aimed, 3:] = np.where(other_nearer[:, None], other, thetau)
        return out


def cross(a, b) -> np.ndarray:
    """a x b (3,) of two 3-vectors: np.cross's floating-point operations (one product and
    one difference per component, bit for bit), on Python floats (the sampler's hot path:
    np.cross's general machinery costs ten times more)."""
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def random_thetau(rng) -> np.ndarray:
    """A uniformly random rotation as theta*u, theta in [0, pi] (unit quaternion method)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    s = np.linalg.norm(q[1:])
    theta = 2 * np.arctan2(s, q[0])
    return q[1:] * (theta / s) if s > 1e-12 else np.zeros(3)
