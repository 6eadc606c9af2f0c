"""estimate_homography against the true G = K (R^T - R^T t n*^T) K^-1 of synthetic scenes."""

import numpy as np
import pytest
from synthetic import K_SKEW, K_SQUARE, paper_scene, random_scene

from ivs_drake.core.homography import estimate_homography


def _relative_error(G, G_true):
    return np.max(np.abs(G - G_true)) / np.max(np.abs(G_true))


@pytest.mark.parametrize("K", [K_SQUARE, K_SKEW], ids=["square", "skew"])
def test_dlt_on_four_plane_points_of_non_planar_scenes(K):
    rng = np.random.default_rng(1)
    for _ in range(60):
        scene = random_scene(rng, K, n_plane=4, n_off=7)
        G = estimate_homography(scene.uv_star, scene.uv, K, scene.plane_idx)
        assert _relative_error(G, scene.G) < 1e-9
        H = np.linalg.solve(K, G @ K)
        assert np.linalg.svd(H, compute_uv=False)[1] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("K", [K_SQUARE, K_SKEW], ids=["square", "skew"])
def test_linearized_algorithm_three_plane_points(K):
    rng = np.random.default_rng(2)
    for i in range(60):
        scene = random_scene(rng, K, n_plane=3, n_off=5 + i % 4)
        G = estimate_homography(scene.uv_star, scene.uv, K, scene.plane_idx)
        assert _relative_error(G, scene.G) < 1e-9


def test_all_points_coplanar_and_unsorted_plane_idx():
    rng = np.random.default_rng(3)
    for _ in range(20):
        scene = random_scene(rng, K_SKEW, n_plane=6, n_off=0)
        G = estimate_homography(scene.uv_star, scene.uv, K_SKEW)
        assert _relative_error(G, scene.G) < 1e-9
        G = estimate_homography(scene.uv_star, scene.uv, K_SKEW, [5, 2, 0, 4])
        assert _relative_error(G, scene.G) < 1e-9


def test_paper_case():
    scene = paper_scene()
    for plane_idx in ([0, 1, 2, 3], [0, 1, 2], [1, 2, 3]):
        G = estimate_homography(scene.uv_star, scene.uv, scene.K, plane_idx)
        assert _relative_error(G, scene.G) < 1e-9


def test_sign_gives_positive_depth_ratios_on_the_plane():
    """(H m*_j)_3 = Z_j / Z*_j > 0 on the plane marks (docs/method.md sec. 9.1)."""
    scene = paper_scene()
    plane = scene.plane_idx
    G = estimate_homography(scene.uv_star, scene.uv, scene.K, plane)
    m_star = np.linalg.solve(scene.K, np.column_stack([scene.uv_star, np.ones(11)]).T)
    H = np.linalg.solve(scene.K, G @ scene.K)
    assert np.all((H @ m_star[:, plane])[2] > 0)  # Z_j / Z*_j > 0


def test_noise_degrades_gracefully():
    rng = np.random.default_rng(4)
    errors = []
    for _ in range(30):
        scene = random_scene(rng, K_SQUARE)
        noisy = scene.uv + rng.normal(scale=0.1, size=scene.uv.shape)
        G = estimate_homography(scene.uv_star, noisy, K_SQUARE, scene.plane_idx)
        errors.append(_relative_error(G, scene.G))
    assert np.median(errors) < 1e-2


# ---------------------------------------------------------------- bad input


def _paper():
    scene = paper_scene()
    return scene.uv_star.copy(), scene.uv.copy(), scene.K.copy()


def test_too_few_points():
    uv_star, uv, K = _paper()
    with pytest.raises(ValueError, match="at least 4 coplanar"):
        estimate_homography(uv_star[:3], uv[:3], K)
    with pytest.raises(ValueError, match="at least 3 points on the plane"):
        estimate_homography(uv_star, uv, K, [0, 1])
    with pytest.raises(ValueError, match="at least 5 marks off the plane, got 4"):
        estimate_homography(uv_star[:7], uv[:7], K, [0, 1, 2])


def test_repeated_points():
    uv_star, uv, K = _paper()
    uv_star[5] = uv_star[2]
    with pytest.raises(ValueError, match=r"uv_star holds repeated points: marks 3 and 6 "
                       r"\(1-based"):
        estimate_homography(uv_star, uv, K, [0, 1, 2, 3])
    uv_star, uv, K = _paper()
    uv[1] = uv[0]
    with pytest.raises(ValueError, match="uv holds repeated points"):
        estimate_homography(uv_star, uv, K, [0, 1, 2, 3])


def test_collinear_plane_points():
    uv_star, uv, K = _paper()
    uv_star[2] = 0.5 * (uv_star[1] + uv_star[3])
    with pytest.raises(ValueError, match=r"uv_star: plane points \[1, 2, 3\] are collinear"):
        estimate_homography(uv_star, uv, K, [0, 1, 2, 3])
    uv_star, uv, K = _paper()
    uv[1] = 0.3 * uv[0] + 0.7 * uv[2]
    with pytest.raises(ValueError, match="uv: plane points .* collinear"):
        estimate_homography(uv_star, uv, K, [0, 1, 2])
    # Five plane points, four of them on one line: the DLT has no unique solution.
    line = np.linspace([100.0, 100.0], [500.0, 300.0], 4)
    pts = np.vstack([line, [[300.0, 400.0]]])
    with pytest.raises(ValueError, match="collinear"):
        estimate_homography(pts, pts + 3.0, K)


def test_degenerate_off_plane_points():
    """Off-plane marks that are in fact on the plane leave the epipole undetermined."""
    rng = np.random.default_rng(5)
    scene = random_scene(rng, K_SQUARE, n_plane=8, n_off=0)
    with pytest.raises(ValueError, match="degenerate"):
        estimate_homography(scene.uv_star, scene.uv, K_SQUARE, [0, 1, 2])


def test_nan_shapes_and_K():
    uv_star, uv, K = _paper()
    bad = uv.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="uv contains NaN or inf"):
        estimate_homography(uv_star, bad, K)
    bad = uv_star.copy()
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match="uv_star contains NaN or inf"):
        estimate_homography(bad, uv, K)
    with pytest.raises(ValueError, match="same number of points"):
        estimate_homography(uv_star, uv[:10], K, [0, 1, 2, 3])
    with pytest.raises(ValueError, match=r"uv must have shape \(n, 2\)"):
        estimate_homography(uv_star, np.column_stack([uv, np.ones(11)]), K)
    singular = K.copy()
    singular[1, 1] = 0.0
    with pytest.raises(ValueError, match="K is singular"):
        estimate_homography(uv_star, uv, singular)


def test_bad_plane_idx():
    uv_star, uv, K = _paper()
    with pytest.raises(ValueError, match="out of range"):
        estimate_homography(uv_star, uv, K, [0, 1, 2, 11])
    with pytest.raises(ValueError, match="repeated indices"):
        estimate_homography(uv_star, uv, K, [0, 1, 2, 2])
    with pytest.raises(ValueError, match="integers"):
        estimate_homography(uv_star, uv, K, [0.0, 1.0, 2.0, 3.0])
