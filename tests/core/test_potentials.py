"""Barrier, visibility and self-occlusion potentials: values, limits, finite differences."""

import numpy as np
import pytest

from ivs_drake.core.camera import project
from ivs_drake.core.polygon import signed_distance_to_hull
from ivs_drake.core.potentials import (
    GuardedPairs,
    barrier,
    occlusion_distances,
    occlusion_potential,
    visibility_potential,
)

W, H = 640.0, 480.0
# the prototype case (docs/method.md sec. 8): the 11 marks in the desired camera frame D (mm), P1 = marks 1-4.
P_DM = np.array([
    (-78.9, -48.2, 484.1), (18.9, -51.1, 504.7), (18.9, 28.2, 515.9), (-78.9, 31.1, 495.3),
    (-199.4, -134.3, 689.5), (184.8, 124.3, 594.1), (72.8, 5.0, 626.6), (-189.5, 129.3, 659.6),
    (-78.2, 111.1, 558.6), (6.4, 96.4, 587.4), (-40.6, 143.9, 610.7),
])
K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
PARTS = [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10]]
PAIRS = [(j, 0) for j in range(4, 11)]  # marks 5-11 against P1


def finite_difference_gradient(f, uv, h=1e-5):
    grad = np.zeros_like(uv)
    for i in range(uv.shape[0]):
        for c in range(2):
            step = np.zeros_like(uv)
            step[i, c] = h
            grad[i, c] = (f(uv + step) - f(uv - step)) / (2 * h)
    return grad


def test_barrier_values_and_limits():
    margin = 40.0
    phi, dphi = barrier(np.array([40.0, 41.0, 1e6]), margin)
    np.testing.assert_array_equal(phi, 0.0)
    np.testing.assert_array_equal(dphi, 0.0)
    assert barrier(20.0, margin)[0] == pytest.approx(-(0.5**2) * np.log(0.5))
    assert barrier(1e-12, margin)[0] > 20  # unbounded as delta -> 0+
    phi, dphi = barrier(np.array([0.0, -3.0]), margin)
    assert np.all(np.isinf(phi)) and np.all(phi > 0) and np.all(np.isnan(dphi))
    assert isinstance(barrier(20.0, margin)[0], float)
    assert barrier(np.ones((2, 3)), margin)[0].shape == (2, 3)


def test_barrier_is_c1_at_margin_and_monotone():
    margin = 40.0
    for h in (1e-2, 1e-4, 1e-6):
        phi, dphi = barrier(margin - h, margin)
        assert 0 < phi < h**2 / margin**2  # phi = O(h^3) in fact
        assert -2 * h / margin**2 < dphi < 0
    delta = np.linspace(0.01, 39.99, 1000)
    phi, dphi = barrier(delta, margin)
    assert np.all(np.diff(phi) < 0) and np.all(dphi < 0)


def test_barrier_derivative_against_finite_differences():
    rng = np.random.default_rng(0)
    delta = rng.uniform(0.5, 45.0, size=500)
    h = 1e-6
    fd = (barrier(delta + h, 40.0)[0] - barrier(delta - h, 40.0)[0]) / (2 * h)
    np.testing.assert_allclose(barrier(delta, 40.0)[1], fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    ("delta", "margin", "match"),
    [(1.0, 0.0, "margin"), (1.0, -1.0, "margin"), (1.0, np.nan, "margin"),
     ([1.0, np.nan], 1.0, "delta contains NaN")],
)
def test_barrier_bad_input(delta, margin, match):
    with pytest.raises(ValueError, match=match):
        barrier(delta, margin)


def test_visibility_zero_deep_inside_and_growing_near_border():
    rng = np.random.default_rng(1)
    uv = rng.uniform([40, 40], [600, 440], size=(11, 2))
    V, grad = visibility_potential(uv, W, H, 40.0)
    assert V == 0.0 and np.all(grad == 0.0)
    values = [visibility_potential([[u, 240.0]], W, H, 40.0)[0] for u in (30, 20, 10, 1, 1e-3)]
    assert values[0] > 0 and np.all(np.diff(values) > 0)
    V, grad = visibility_potential([[10.0, 240.0]], W, H, 40.0)
    assert grad[0, 0] < 0 and grad[0, 1] == 0  # pushes the point back toward u > 10
    V_right, grad_right = visibility_potential([[W - 10.0, 240.0]], W, H, 40.0)
    assert V_right == pytest.approx(V) and grad_right[0, 0] == pytest.approx(-grad[0, 0])
    for outside in ([[0.0, 240.0]], [[-5.0, 240.0]], [[320.0, H + 1]]):
        V, grad = visibility_potential(outside, W, H, 40.0)
        assert V == np.inf and np.all(np.isnan(grad))


def test_visibility_gradient_against_finite_differences():
    rng = np.random.default_rng(2)
    for _ in range(100):
        uv = rng.uniform([1, 1], [W - 1, H - 1], size=(11, 2))
        uv[:3] = rng.uniform([1, 1], [60, 60], size=(3, 2))  # corner: two borders active
        V, grad = visibility_potential(uv, W, H, 40.0)
        fd = finite_difference_gradient(lambda x: visibility_potential(x, W, H, 40.0)[0], uv)
        assert V > 0
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


def test_visibility_bad_input():
    with pytest.raises(ValueError, match="alpha_px"):
        visibility_potential([[1.0, 2.0]], W, H, 0.0)
    with pytest.raises(ValueError, match="width_px"):
        visibility_potential([[1.0, 2.0]], -W, H, 40.0)
    with pytest.raises(ValueError, match="uv contains NaN"):
        visibility_potential([[np.nan, 2.0]], W, H, 40.0)
    with pytest.raises(ValueError, match="uv must have shape"):
        visibility_potential([1.0, 2.0], W, H, 40.0)


def test_occlusion_distances_match_hull_distance():
    rng = np.random.default_rng(3)
    for _ in range(50):
        uv = rng.uniform(0, 640, size=(11, 2))
        delta = occlusion_distances(uv, PAIRS + [(0, 2), (3, 1)], PARTS)
        expected = [signed_distance_to_hull(uv[j], uv[PARTS[p]])[0] for j, p in PAIRS]
        expected += [signed_distance_to_hull(uv[j], uv[PARTS[p]])[0] for j, p in [(0, 2), (3, 1)]]
        np.testing.assert_allclose(delta, expected, atol=1e-12)


def test_paper_case_desired_image_is_safe():
    """docs/method.md sec. 9.4: the desired image must lie in both safe sets (V = 0 there)."""
    uv_star = project(P_DM, K)
    V_fs, grad_fs = visibility_potential(uv_star, W, H, 40.0)
    V_os, grad_os, delta = occlusion_potential(uv_star, PAIRS, PARTS, 37.0, 20.0)
    assert V_fs == 0.0 and V_os == 0.0 and np.all(grad_fs == 0) and np.all(grad_os == 0)
    assert delta.min() >= 37.0 + 20.0


def test_occlusion_zero_far_inf_close():
    uv = project(P_DM, K)
    assert occlusion_potential(uv, PAIRS, PARTS, 37.0, 20.0)[0] == 0.0
    inside = uv.copy()
    inside[6] = uv[:4].mean(axis=0)  # mark 7 inside P1's image
    V, grad, delta = occlusion_potential(inside, PAIRS, PARTS, 37.0, 20.0)
    assert V == np.inf and np.all(np.isnan(grad)) and delta[2] < 0
    assert occlusion_potential([[0, 0], [10, 0], [0, 10], [50, 0]], [(3, 0)], [[0, 1, 2]], 0.0,
                               45.0)[0] > 0  # xi = 0 is allowed


def test_occlusion_gradient_against_finite_differences():
    rng = np.random.default_rng(4)
    xi, l_px, checked = 37.0, 20.0, 0
    while checked < 100:
        uv = rng.uniform(100, 540, size=(11, 2))
        uv[:4] = rng.uniform(250, 390, size=(4, 2))
        delta = occlusion_distances(uv, PAIRS, PARTS)
        if delta.min() <= xi + 0.5 or delta.min() >= xi + l_px:
            continue  # outside the domain or the potential is inactive
        V, grad, _ = occlusion_potential(uv, PAIRS, PARTS, xi, l_px)
        fd = finite_difference_gradient(
            lambda x: occlusion_potential(x, PAIRS, PARTS, xi, l_px)[0], uv
        )
        assert V > 0 and np.any(grad[:4] != 0)  # the hull's points get a share
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(grad.sum(axis=0), 0, atol=1e-9)  # translation invariance
        checked += 1


def test_guarded_pairs_object_matches_functions():
    rng = np.random.default_rng(5)
    guard = GuardedPairs(PAIRS + [(0, 1)], PARTS, 11)
    for _ in range(20):
        uv = rng.uniform(0, 640, size=(11, 2))
        np.testing.assert_array_equal(
            guard.distances(uv), occlusion_distances(uv, PAIRS + [(0, 1)], PARTS)
        )
        a, b = guard.potential(uv, 5.0, 30.0), occlusion_potential(uv, PAIRS + [(0, 1)], PARTS,
                                                                   5.0, 30.0)
        assert a[0] == b[0]
        np.testing.assert_array_equal(a[1], b[1])
    V, grad, delta = occlusion_potential(np.zeros((3, 2)), [], [], 1.0, 1.0)
    assert V == 0.0 and grad.shape == (3, 2) and delta.shape == (0,)


@pytest.mark.parametrize(
    ("pairs", "parts", "xi", "l_px", "match"),
    [
        ([(11, 0)], PARTS, 37.0, 20.0, "mark index = 11 is out of range"),
        ([(4, 3)], PARTS, 37.0, 20.0, "part index = 3 is out of range"),
        ([(2, 0)], PARTS, 37.0, 20.0, "mark 2 belongs to part 0"),
        ([(4.5, 0)], PARTS, 37.0, 20.0, "must be an integer index"),
        ([(4, 0, 1)], PARTS, 37.0, 20.0, "must be a .mark_index, part_index. pair"),
        ([(4, 0)], [[0]], 37.0, 20.0, "needs >= 2 marks"),
        ([(4, 0)], [[0, 12]], 37.0, 20.0, r"part_points\[0\]\[1\] = 12 is out of range"),
        ([(4, 0)], PARTS, -1.0, 20.0, "xi_px"),
        ([(4, 0)], PARTS, 37.0, 0.0, "l_px"),
    ],
)
def test_occlusion_bad_input(pairs, parts, xi, l_px, match):
    uv = project(P_DM, K)
    with pytest.raises(ValueError, match=match):
        occlusion_potential(uv, pairs, parts, xi, l_px)


def test_occlusion_coincident_part_images_raise():
    uv = project(P_DM, K)
    uv[:4] = uv[0]
    with pytest.raises(ValueError, match="coincide"):
        occlusion_distances(uv, PAIRS, PARTS)
