"""Homography decomposition H = R + t n^T against synthetic ground truth."""

import numpy as np
import pytest

from ivs_drake.core.decomposition import decompose_homography
from ivs_drake.core.pose import look_at
from ivs_drake.core.rotation import rotation_from_thetau


def _contains(solutions, R, t, n, tol=1e-9):
    return any(np.allclose(Ri, R, atol=tol) and np.allclose(ti, t, atol=tol)
               and np.allclose(ni, n, atol=tol) for Ri, ti, ni in solutions)


def _normalized(H):
    return H / np.linalg.svd(H, compute_uv=False)[1]


def test_random_motions_are_recovered():
    rng = np.random.default_rng(0)
    for _ in range(500):
        R = rotation_from_thetau(rng.normal(size=3) * 0.8)
        t = rng.normal(size=3) * rng.uniform(0.05, 2.0)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        solutions = decompose_homography(_normalized(R + np.outer(t, n)))
        assert len(solutions) == 4
        for Ri, ti, ni in solutions:  # every solution reproduces H and is a rotation
            np.testing.assert_allclose(Ri + np.outer(ti, ni), R + np.outer(t, n), atol=1e-9)
            np.testing.assert_allclose(Ri.T @ Ri, np.eye(3), atol=1e-9)
            assert np.linalg.det(Ri) == pytest.approx(1.0)
        assert _contains(solutions, R, t, n)


def test_axis_aligned_displacement():
    """A camera moved along x only and looking back at the plane (cv2 gave NaN here)."""
    X = look_at([-0.4, 0.0, 0.0], [0.0, 0.0, 0.5])
    R_DC, p_DC = X[:3, :3], X[:3, 3]
    n, d = np.array([0.0, 0.0, 1.0]), 0.5  # plane z = 0.5 in D
    R, t = R_DC.T, -R_DC.T @ p_DC / d       # X_C = R X_D + t d
    H = R + np.outer(t, n)
    assert np.linalg.svd(H, compute_uv=False)[1] == pytest.approx(1.0)  # sigma_2 = 1 always
    solutions = decompose_homography(H)
    assert all(np.all(np.isfinite(Ri)) for Ri, _, _ in solutions)
    assert _contains(solutions, R, t, n)


def test_pure_rotation():
    R = rotation_from_thetau([0.1, -0.4, 0.3])
    [(Ri, ti, ni)] = decompose_homography(R)
    np.testing.assert_allclose(Ri, R, atol=1e-12)
    assert np.all(ti == 0) and np.all(np.isnan(ni))
