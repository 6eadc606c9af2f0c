"""Synthetic ground truth shared by the homography, reconstruction and prediction tests.

Everything is built from 3D points and poses, never from the code under test: the desired
camera frame D is the reference, the current camera C has pose X_DC = (R_DC, p_DC), the
reference plane is n*^T X_D = d*, and the marks plane_idx lie on it (docs/method.md sec. 4).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from ivs_drake.core.rotation import rotation_from_thetau

K_SQUARE = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
K_SKEW = np.array([[820.0, 6.0, 312.0], [0.0, 790.0, 247.0], [0.0, 0.0, 1.0]])
WIDTH, HEIGHT = 640, 480


@dataclass(frozen=True)
class Scene:
    """A true scene: marks p_DP (n, 3) in D, plane (n_star, d_star), pose X_DC, camera K."""

    K: np.ndarray
    p_DP: np.ndarray
    plane_idx: np.ndarray
    n_star: np.ndarray
    d_star: float
    R_DC: np.ndarray
    p_DC: np.ndarray

    @property
    def t(self) -> np.ndarray:
        return self.p_DC / self.d_star

    @property
    def Z_star(self) -> np.ndarray:
        return self.p_DP[:, 2]

    @property
    def kappa(self) -> np.ndarray:
        """k_j = d_j / Z*_j, d_j = n*^T X*_j - d* (eq. 15)."""
        return (self.p_DP @ self.n_star - self.d_star) / self.Z_star

    @property
    def rho_star(self) -> np.ndarray:
        return self.Z_star / self.d_star

    @property
    def G(self) -> np.ndarray:
        """True G = K H K^-1 with H = R^T - R^T t n*^T (eqs. 11, 12)."""
        H = self.R_DC.T - np.outer(self.R_DC.T @ self.t, self.n_star)
        return self.K @ H @ np.linalg.inv(self.K)

    @property
    def uv_star(self) -> np.ndarray:
        return project_true(self.p_DP, self.K)

    @property
    def uv(self) -> np.ndarray:
        return self.image_at(self.R_DC, self.p_DC)[0]

    def image_at(self, R_DC, p_DC) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (n, 2) and rho = Z / d* (n,) seen from the camera pose (R_DC, p_DC)."""
        p_CP = (self.p_DP - p_DC) @ R_DC
        return project_true(p_CP, self.K), p_CP[:, 2] / self.d_star


def project_true(p_CP: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pinhole projection (n, 2) of points (n, 3) in the camera frame, written out here."""
    m = p_CP / p_CP[:, 2:3]
    return m @ K[:2, :].T


def look_at(p_DC: np.ndarray, target: np.ndarray, roll: float) -> np.ndarray:
    """R_DC of a camera at p_DC whose optical axis points at target, rolled about it."""
    z = target - p_DC
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    return R @ rotation_from_thetau([0.0, 0.0, roll])


def _inside(uv: np.ndarray, margin_px: float) -> bool:
    return bool(np.all((uv >= margin_px) & (uv <= [WIDTH - margin_px, HEIGHT - margin_px])))


def min_height_ratio(uv: np.ndarray) -> float:
    """Smallest triangle height / longest side over every triple of the (m, 2) points."""
    worst = np.inf
    for tri in combinations(range(len(uv)), 3):
        a, b, c = uv[list(tri)]
        area2 = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        side = max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b))
        worst = min(worst, area2 / side**2)
    return worst


def random_scene(rng, K=K_SQUARE, n_plane=4, n_off=7, margin_px=30.0) -> Scene:
    """A random non-planar scene, every mark inside both images (rejection sampling).

    The plane marks are back-projected onto a random plane from desired pixels spread
    around a random circle; the off-plane marks from random pixels at 0.6-0.9 or 1.15-1.6 times the plane depth.
    The current camera looks at the marks from a random pose on the same side of the plane.
    Plane marks are well spread in both images (no triangle flatter than 0.15).
    """
    while True:
        d_star = rng.uniform(0.4, 0.8)
        n_star = np.array([*rng.uniform(-0.4, 0.4, 2), 1.0])
        n_star /= np.linalg.norm(n_star)
        pix = rng.uniform([80, 60], [WIDTH - 80, HEIGHT - 60], (n_plane + n_off, 2))
        angle = (np.arange(n_plane) + rng.uniform(-0.25, 0.25, n_plane)) * 2 * np.pi / n_plane
        pix[:n_plane] = (rng.uniform([220, 170], [WIDTH - 220, HEIGHT - 170])
                         + rng.uniform(60, 150) * np.column_stack([np.cos(angle), np.sin(angle)]))
        m = np.column_stack([pix, np.ones(len(pix))]) @ np.linalg.inv(K).T
        factor = np.ones(len(pix))
        sign = rng.choice([-1.0, 1.0], n_off)
        factor[n_plane:] = np.where(sign > 0, rng.uniform(1.15, 1.6, n_off),
                                    rng.uniform(0.6, 0.9, n_off))
        p_DP = m * (d_star / (m @ n_star) * factor)[:, None]
        centroid = p_DP.mean(axis=0)
        direction = rng.normal(size=3) * [0.5, 0.5, 0.0] + [0.0, 0.0, -1.0]
        direction /= np.linalg.norm(direction)
        p_DC = centroid + direction * np.linalg.norm(centroid) * rng.uniform(0.7, 1.4)
        R_DC = look_at(p_DC, centroid + rng.normal(scale=0.03, size=3), rng.uniform(-2, 2))
        scene = Scene(K, p_DP, np.arange(n_plane), n_star, d_star, R_DC, p_DC)
        if n_star @ p_DC >= d_star:  # current camera behind the plane
            continue
        uv, rho = scene.image_at(R_DC, p_DC)
        plane = scene.plane_idx
        if (np.all(rho > 0.2) and _inside(uv, margin_px) and _inside(scene.uv_star, margin_px)
                and min(min_height_ratio(uv[plane]), min_height_ratio(scene.uv_star[plane])) > 0.15):
            return scene


def paper_scene() -> Scene:
    """The 11-mark case of the prototype case (docs/method.md sec. 8) (metres), marks 1-4 (indices 0-3) on P1.

    The table rounds the marks to 0.1 mm; marks 1-4 are snapped onto the stated plane
    (they move by < 0.04 mm) so that they are exactly coplanar.
    """
    p_DP = 1e-3 * np.array([
        [-78.9, -48.2, 484.1], [18.9, -51.1, 504.7], [18.9, 28.2, 515.9], [-78.9, 31.1, 495.3],
        [-199.4, -134.3, 689.5], [184.8, 124.3, 594.1], [72.8, 5.0, 626.6], [-189.5, 129.3, 659.6],
        [-78.2, 111.1, 558.6], [6.4, 96.4, 587.4], [-40.6, 143.9, 610.7],
    ])
    n_star = np.array([-0.207912, -0.136132, 0.968628])
    n_star /= np.linalg.norm(n_star)
    d_star = 0.491913
    p_DP[:4] -= np.outer(p_DP[:4] @ n_star - d_star, n_star)
    R_DC = rotation_from_thetau([0.849052, -0.117362, 1.160727])
    return Scene(K_SQUARE, p_DP, np.arange(4), n_star, d_star, R_DC,
                 np.array([-0.30, 0.53, 0.07]))


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (degrees) of the rotation R_a^T R_b."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
