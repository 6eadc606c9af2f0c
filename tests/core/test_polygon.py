"""Signed distance to a convex hull: brute force, finite differences, edge cases."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay, cKDTree

from ivs_drake.core.polygon import (
    _nearest_edges_numpy,
    convex_hull_indices,
    hull_edges,
    hull_of_list,
    nearest_edges,
    signed_distance_to_hull,
    signed_distances_to_hull,
)

SQUARE = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])


def random_polygon(rng, m=None):
    """m random points (3..6) spread over a few hundred pixels, not nearly collinear."""
    while True:
        points = rng.uniform(0, 300, size=(m or rng.integers(3, 7), 2))
        if ConvexHull(points).volume > 2000:
            return points


def brute_signed_distances(queries, points, samples=20000):
    """Distance to a dense sampling of the hull boundary (scipy hull), sign from Delaunay."""
    corners = points[ConvexHull(points).vertices]
    ends = np.roll(corners, -1, axis=0)
    t = np.linspace(0, 1, samples // len(corners))[:, None, None]
    boundary = (corners + t * (ends - corners)).reshape(-1, 2)
    d = cKDTree(boundary).query(queries)[0]
    return np.where(Delaunay(points).find_simplex(queries) >= 0, -d, d)


def test_known_values_square():
    assert signed_distance_to_hull([5, 2], SQUARE)[0] == pytest.approx(-2.0)
    assert signed_distance_to_hull([13, 14], SQUARE)[0] == pytest.approx(5.0)
    assert signed_distance_to_hull([5, -3], SQUARE)[0] == pytest.approx(3.0)
    _, grad_q, grad_points = signed_distance_to_hull([5, 2], SQUARE)
    np.testing.assert_allclose(grad_q, [0, -1])  # inside: the outward normal of edge v = 0
    np.testing.assert_allclose(grad_points[[0, 1]], [[0, 0.5], [0, 0.5]])
    np.testing.assert_allclose(grad_points[[2, 3]], 0)
    _, grad_q, grad_points = signed_distance_to_hull([13, 14], SQUARE)  # vertex feature
    np.testing.assert_allclose(grad_q, [0.6, 0.8])
    np.testing.assert_allclose(grad_points[2], [-0.6, -0.8])
    np.testing.assert_allclose(grad_points[[0, 1, 3]], 0)


def test_on_boundary_gives_outward_normal():
    delta, grad_q, _ = signed_distance_to_hull([10, 4], SQUARE)
    assert delta == 0.0
    np.testing.assert_allclose(grad_q, [1, 0])


def test_hull_matches_scipy_and_is_positively_oriented():
    rng = np.random.default_rng(0)
    for _ in range(200):
        points = rng.uniform(-50, 50, size=(rng.integers(3, 12), 2))
        hull = convex_hull_indices(points)
        assert set(hull.tolist()) == set(ConvexHull(points).vertices.tolist())
        x, y = points[hull].T
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


def test_hull_drops_interior_collinear_and_duplicate_points():
    points = [[0, 0], [1, 1], [1, 0], [0, 1], [0.5, 0.5], [0.5, 0], [1, 1]]
    hull = convex_hull_indices(points).tolist()
    assert hull[:2] == [0, 2] and hull[2] in (1, 6) and hull[3] == 3  # (1, 1) is duplicated
    assert sorted(convex_hull_indices([[0, 0], [2, 2], [1, 1]]).tolist()) == [0, 1]


def test_signed_distance_against_brute_force():
    rng = np.random.default_rng(1)
    for _ in range(30):
        points = random_polygon(rng)
        queries = rng.uniform(-100, 400, size=(30, 2))
        delta, _, _ = signed_distances_to_hull(queries, points)
        brute = brute_signed_distances(queries, points)
        np.testing.assert_allclose(delta, brute, atol=0.05)  # sampling step ~0.1 px


def test_python_and_numpy_kernels_agree():
    rng = np.random.default_rng(2)
    for _ in range(100):
        points = random_polygon(rng)
        queries = rng.uniform(-100, 400, size=(8, 2))
        edges = hull_edges(hull_of_list(points.tolist()))
        vectorized = _nearest_edges_numpy(queries, points, edges)
        records = np.array(nearest_edges(queries.tolist(), points.tolist(), edges))
        for column, expected in zip((0, slice(1, 3), 3, 4, 5), vectorized):
            np.testing.assert_allclose(records[:, column], expected, atol=1e-12)


@pytest.mark.parametrize("scale", [1e300, 1e160, 1e-160, 1e-300])
def test_any_finite_scale_gives_the_scaled_answer(scale):
    """Pixels of 1e300 (truth.focal_scale 1e300) made every squared distance inf or NaN, no
    edge was ever nearer than inf, and nearest_edges ended in an UnboundLocalError."""
    rng = np.random.default_rng(3)
    points = random_polygon(rng, 5)
    queries = rng.uniform(-100, 400, size=(8, 2))
    edges = hull_edges(hull_of_list(points.tolist()))
    expected = np.array(nearest_edges(queries.tolist(), points.tolist(), edges))
    records = np.array(nearest_edges((queries * scale).tolist(), (points * scale).tolist(), edges))
    vectorized = _nearest_edges_numpy(queries * scale, points * scale, edges)
    np.testing.assert_allclose(records[:, 0] / scale, expected[:, 0], rtol=1e-9)
    np.testing.assert_allclose(vectorized[0] / scale, expected[:, 0], rtol=1e-9)
    np.testing.assert_allclose(records[:, 1:3], expected[:, 1:3], atol=1e-9)  # g (a vertex
    # shared by two edges may be reported as the end of either)
    delta, _, _ = signed_distances_to_hull(queries * scale, points * scale)
    np.testing.assert_allclose(delta / scale, expected[:, 0], rtol=1e-9)
    assert convex_hull_indices(points * scale).tolist() == convex_hull_indices(points).tolist()


def test_far_query_and_non_finite_coordinates():
    edges = hull_edges(hull_of_list(SQUARE.tolist()))
    for far in ([1e200, 5.0], [-1e300, 1e250]):
        (delta, gx, gy, *_), = nearest_edges([far], SQUARE.tolist(), edges)
        assert delta == pytest.approx(np.hypot(*far), rel=1e-12)
        assert (gx, gy) == pytest.approx(np.array(far) / np.hypot(*far), abs=1e-12)
        vectorized = _nearest_edges_numpy(np.array([far]), SQUARE, edges)
        assert vectorized[0][0] == pytest.approx(delta, rel=1e-12)
    for bad in ([np.inf, 0.0], [np.nan, 0.0]):
        with pytest.raises(ValueError, match="finite"):
            nearest_edges([bad], SQUARE.tolist(), edges)
        with pytest.raises(ValueError, match="finite"):
            _nearest_edges_numpy(np.array([bad]), SQUARE, edges)


def central_difference(f, x, h):
    """Central, forward and backward differences of scalar f at x (flattened)."""
    x = np.asarray(x, dtype=float)
    central, one_sided = np.zeros(x.size), np.zeros((2, x.size))
    f0 = f(x)
    for i in range(x.size):
        step = np.zeros(x.size)
        step[i] = h
        step = step.reshape(x.shape)
        fp, fm = f(x + step), f(x - step)
        central[i] = (fp - fm) / (2 * h)
        one_sided[:, i] = (fp - f0) / h, (f0 - fm) / h
    return central, one_sided


def test_gradients_against_finite_differences():
    rng = np.random.default_rng(3)
    h, checked, kinks = 1e-5, 0, 0
    for _ in range(200):
        points = random_polygon(rng)
        q = rng.uniform(-100, 400, size=2)
        _, grad_q, grad_points = signed_distance_to_hull(q, points)
        fd_q, sided_q = central_difference(
            lambda x, p=points: signed_distance_to_hull(x, p)[0], q, h
        )
        fd_p, sided_p = central_difference(lambda x, q=q: signed_distance_to_hull(q, x)[0], points, h)
        if np.abs(sided_q[0] - sided_q[1]).max() > 1e-3 or np.abs(
            sided_p[0] - sided_p[1]
        ).max() > 1e-3:
            kinks += 1  # the nearest feature switches within h: not differentiable
            continue
        np.testing.assert_allclose(grad_q, fd_q, atol=1e-6)
        np.testing.assert_allclose(grad_points.ravel(), fd_p, atol=1e-6)
        np.testing.assert_allclose(grad_q + grad_points.sum(axis=0), 0, atol=1e-12)
        checked += 1
    print(f'gradient checks: {checked} compared, {kinks} skipped at a kink')
    assert checked >= 190 and kinks <= 10


def test_segment_hull_two_points_and_collinear():
    segment = [[0.0, 0.0], [10.0, 0.0]]
    assert signed_distance_to_hull([5, 3], segment)[0] == pytest.approx(3.0)
    assert signed_distance_to_hull([5, -3], segment)[0] == pytest.approx(3.0)
    assert signed_distance_to_hull([13, 4], segment)[0] == pytest.approx(5.0)
    collinear = [[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]]
    delta, grad_q, grad_points = signed_distance_to_hull([5, -3], collinear)
    assert delta == pytest.approx(3.0)
    np.testing.assert_allclose(grad_q, [0, -1])
    np.testing.assert_allclose(grad_points, [[0, 0.5], [0, 0], [0, 0.5]])
    rng = np.random.default_rng(4)
    deltas = signed_distances_to_hull(rng.uniform(-20, 20, size=(500, 2)), segment)[0]
    assert np.all(deltas >= 0)


def test_batch_matches_single():
    rng = np.random.default_rng(5)
    points = random_polygon(rng, 5)
    queries = rng.uniform(-100, 400, size=(200, 2))
    delta, grad_q, grad_points = signed_distances_to_hull(queries, points)
    for k in (0, 57, 199):
        single = signed_distance_to_hull(queries[k], points)
        assert single[0] == pytest.approx(delta[k], abs=1e-12)
        np.testing.assert_allclose(single[1], grad_q[k], atol=1e-12)
        np.testing.assert_allclose(single[2], grad_points[k], atol=1e-12)


@pytest.mark.parametrize(
    ("q", "points", "match"),
    [
        ([np.nan, 0], SQUARE, "q contains NaN"),
        ([0, 0, 0], SQUARE, "q must have shape"),
        ([0, 0], [[1.0, np.inf], [0, 0], [1, 1]], "points contains NaN"),
        ([0, 0], [[1.0, 2.0]], "at least 2 points"),
        ([0, 0], [[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]], "coincide"),
        ([0, 0], [[1.0, 2.0, 3.0]] * 3, "points must have shape"),
    ],
)
def test_bad_input_raises(q, points, match):
    with pytest.raises(ValueError, match=match):
        signed_distance_to_hull(q, points)
