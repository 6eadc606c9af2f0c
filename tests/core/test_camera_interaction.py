"""Projection, pixel <-> normalized conversion and the interaction matrix (eq. 20)."""

import numpy as np
import pytest

from ivs_drake.core.camera import (
    BORDER_TOUCH_PX,
    Intrinsics,
    border_margin,
    disk_touches_border,
    normalized_to_pixels,
    pixels_to_normalized,
    project,
)
from ivs_drake.core.interaction import (
    interaction_matrix,
    interaction_matrix_pixels,
    interaction_matrix_rho,
)
from ivs_drake.core.rotation import rotation_from_thetau

K_SKEW = np.array([[810.0, 3.5, 322.0], [0.0, 790.0, 236.0], [0.0, 0.0, 1.0]])


def random_points_C(rng, n=11):
    return np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(0.4, 1.2, n)])


def test_intrinsics_matrix_and_round_trip():
    cam = Intrinsics.from_matrix(K_SKEW, 640, 480)
    np.testing.assert_array_equal(cam.K, K_SKEW)
    rng = np.random.default_rng(2)
    uv = rng.uniform(0, 640, (50, 2))
    np.testing.assert_allclose(normalized_to_pixels(pixels_to_normalized(uv, cam.K), cam.K), uv)


def test_project_matches_homogeneous_product():
    rng = np.random.default_rng(3)
    p = random_points_C(rng)
    h = (K_SKEW @ p.T).T
    np.testing.assert_allclose(project(p, K_SKEW), h[:, :2] / h[:, 2:], rtol=1e-12)


def test_border_margin_signs():
    m = border_margin([[10.0, 200.0], [-5.0, 100.0], [320.0, 470.0]], 640, 480)
    np.testing.assert_allclose(m, [10.0, -5.0, 10.0])


def _twist_motion(p_C, T_c, dt):
    """Points expressed in C after the camera moves by the twist T_c = [v; w] (in C) for dt."""
    v, w = T_c[:3], T_c[3:]
    R = rotation_from_thetau(w * dt)  # C' orientation in C (first order is enough with dt -> 0)
    return (R.T @ (p_C - v * dt).T).T


def test_interaction_matrix_finite_differences():
    rng = np.random.default_rng(4)
    h = 1e-7
    for _ in range(200):
        p = random_points_C(rng)
        T_c = rng.normal(size=6)
        L = interaction_matrix(p[:, :2] / p[:, 2:], p[:, 2])
        xy_plus = _project_xy(_twist_motion(p, T_c, h))
        xy_minus = _project_xy(_twist_motion(p, T_c, -h))
        np.testing.assert_allclose((xy_plus - xy_minus).ravel() / (2 * h), L @ T_c, atol=2e-6)
        uv_plus, uv_minus = project(_twist_motion(p, T_c, h), K_SKEW), project(
            _twist_motion(p, T_c, -h), K_SKEW
        )
        L_p = interaction_matrix_pixels(project(p, K_SKEW), p[:, 2], K_SKEW)
        np.testing.assert_allclose((uv_plus - uv_minus).ravel() / (2 * h), L_p @ T_c, atol=2e-3)


def _project_xy(p):
    return p[:, :2] / p[:, 2:]


def test_rho_form_equals_depth_form():
    rng = np.random.default_rng(5)
    p = random_points_C(rng)
    uv = project(p, K_SKEW)
    d_star = 0.49
    np.testing.assert_allclose(
        interaction_matrix_rho(uv, p[:, 2] / d_star, d_star, K_SKEW),
        interaction_matrix_pixels(uv, p[:, 2], K_SKEW),
        rtol=1e-12,
    )


def test_bad_input():
    with pytest.raises(ValueError, match="behind the camera"):
        project([[0.0, 0.0, -1.0]], K_SKEW)
    with pytest.raises(ValueError, match="focal"):
        project([[0.0, 0.0, 1.0]], np.diag([0.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="same number"):
        interaction_matrix(np.zeros((3, 2)), np.ones(2))
    with pytest.raises(ValueError, match="Z must be > 0"):
        interaction_matrix(np.zeros((2, 2)), [1.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        pixels_to_normalized([[np.inf, 0.0]], K_SKEW)
    with pytest.raises(ValueError, match="shape"):
        pixels_to_normalized(np.zeros((3, 3)), K_SKEW)
    with pytest.raises(ValueError, match="d_star"):
        interaction_matrix_rho(np.zeros((1, 2)), [1.0], -1.0, K_SKEW)
    with pytest.raises(ValueError, match="focal lengths"):
        Intrinsics(0.0, 800.0, 320.0, 240.0, 640, 480)


def test_a_disk_touches_the_border_within_its_radius_and_the_touch_margin():
    """Disks of radius 4 px in a 640 x 480 image, their centres 2, 5.4, 5.6 and 100 px from
    the left border, one behind the camera (margin -inf): touching up to 4 + 1.5 px."""
    uv = np.array([[2.0, 240.0], [5.4, 240.0], [5.6, 240.0], [100.0, 240.0]])
    margin = np.append(border_margin(uv, 640, 480), -np.inf)
    touching = disk_touches_border(margin, np.full(5, 4.0))
    assert BORDER_TOUCH_PX == 1.5
    assert touching.tolist() == [True, True, False, False, True]
