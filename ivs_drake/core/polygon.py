"""Signed distance from image points to the convex hull of other image points.

The image of a part P of the object is the convex hull of the images of its marks
(paper sec. 3.5.2, METHOD.md sec. 5 and 9.5). The occlusion potential needs the signed
distance delta_jP (pixels) of mark j's image to that polygon, positive outside and
negative inside, and its gradient with respect to every image point involved. The hull
is recomputed at each call, so the gradient reflects the current set of hull vertices.

Orientation: hull vertices are returned with a positive signed area in the (u, v)
coordinates, i.e. counter-clockwise in a frame with u right and v up (on screen, with
v down, they appear clockwise). For such a polygon the interior lies to the left of each
edge a -> b, ``cross(b - a, q - a) > 0``, and the outward unit normal of the edge is
``(e_v, -e_u) / |e|`` with e = b - a.

Gradient (envelope theorem): with c = a + t (b - a) the closest point of the nearest edge
[a, b] (t in [0, 1]) and g = d delta / d q (the unit vector from c to q outside, the
outward edge normal inside), d delta / d a = -(1 - t) g and d delta / d b = -t g; every
other point gets zero. When the closest feature is a vertex (t = 0 or 1) the gradient goes
to that vertex only. Where the nearest feature switches the distance is not differentiable
(a measure-zero set); one of the one-sided gradients is returned there.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite_array, as_points


def convex_hull_indices(points) -> np.ndarray:
    """Indices (h,) of the convex hull's vertices of ``points`` (m, 2), positive orientation.

    Andrew's monotone chain; collinear and duplicate points are dropped, so a set of
    collinear points gives its two end points (h = 2). Raises ValueError when fewer than
    2 points are given, on NaN/inf, or when all points coincide.

    >>> convex_hull_indices([[0, 0], [1, 1], [1, 0], [0, 1], [0.5, 0.5]]).tolist()
    [0, 2, 1, 3]
    """
    points = as_points(points, "points", min_count=2)
    return np.asarray(_monotone_chain(points), dtype=np.intp)


def _monotone_chain(points: np.ndarray) -> list[int]:
    """Hull indices of validated points (m, 2); raises ValueError if they all coincide."""
    if not np.any(np.ptp(points, axis=0) > 0):
        raise ValueError("points: all points coincide, their hull is degenerate")
    pts = points.tolist()
    order = sorted(range(len(pts)), key=lambda i: (pts[i][0], pts[i][1]))

    def half(sequence):
        chain: list[int] = []
        for i in sequence:
            px, py = pts[i]
            while len(chain) >= 2:
                ox, oy = pts[chain[-2]]
                ax, ay = pts[chain[-1]]
                if (ax - ox) * (py - oy) - (ay - oy) * (px - ox) > 0:
                    break
                chain.pop()
            chain.append(i)
        return chain

    lower = half(order)
    upper = half(reversed(order))
    return lower[:-1] + upper[:-1]


def signed_distance_to_hull(q, points):
    """Signed distance (pixels) from the point q (2,) to the convex hull of points (m, 2).

    Positive outside, negative inside (minus the distance to the nearest edge). With
    m = 2, or collinear points, the hull is a segment and the distance is >= 0.

    Returns:
        delta: float, the signed distance.
        grad_q: (2,) d delta / d q.
        grad_points: (m, 2) d delta / d points; non-zero only on the end points of the
            nearest edge (or on the nearest vertex).

    >>> square = [[0, 0], [10, 0], [10, 10], [0, 10]]
    >>> float(signed_distance_to_hull([5, 2], square)[0]), float(signed_distance_to_hull(
    ...     [13, 14], square)[0])
    (-2.0, 5.0)
    """
    q = as_finite_array(q, "q", (2,))
    delta, grad_q, grad_points = signed_distances_to_hull(q[None, :], points)
    return float(delta[0]), grad_q[0], grad_points[0]


def signed_distances_to_hull(q, points):
    """Batch form of :func:`signed_distance_to_hull`: k points q (k, 2) against one hull.

    Returns delta (k,), grad_q (k, 2), grad_points (k, m, 2).
    """
    q = as_points(q, "q")
    points = as_points(points, "points", min_count=2)
    return hull_distances(q, points, _monotone_chain(points))


def hull_distances(q: np.ndarray, points: np.ndarray, hull: list[int]):
    """Signed distances of validated q (k, 2) to the hull ``hull`` (indices) of points (m, 2).

    Unchecked kernel shared by the public functions and the occlusion potential; ``hull``
    must come from :func:`convex_hull_indices` on the same points.
    """
    k = q.shape[0]
    is_polygon = len(hull) >= 3
    ia = np.asarray(hull if is_polygon else hull[:1], dtype=np.intp)
    ib = np.roll(ia, -1) if is_polygon else np.asarray(hull[1:2], dtype=np.intp)
    a = points[ia]
    e = points[ib] - a
    e2 = np.einsum("ij,ij->i", e, e)
    w = q[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("kij,ij->ki", w, e) / e2, 0.0, 1.0)
    diff = w - t[..., None] * e
    d2 = np.einsum("kij,kij->ki", diff, diff)
    rows = np.arange(k)
    j = np.argmin(d2, axis=1)
    d = np.sqrt(d2[rows, j])
    if is_polygon:
        cross = e[None, :, 0] * w[..., 1] - e[None, :, 1] * w[..., 0]
        sign = np.where(np.all(cross > 0, axis=1), -1.0, 1.0)
    else:
        sign = np.ones(k)
    ej = e[j]
    normal = np.column_stack([ej[:, 1], -ej[:, 0]]) / np.sqrt(e2[j])[:, None]
    dj = diff[rows, j]
    safe_d = np.where(d > 0, d, 1.0)
    grad_q = np.where((d > 0)[:, None], sign[:, None] * dj / safe_d[:, None], normal)
    tj = t[rows, j][:, None]
    grad_points = np.zeros((k, points.shape[0], 2))
    grad_points[rows, ia[j]] = -(1.0 - tj) * grad_q
    grad_points[rows, ib[j]] = -tj * grad_q
    return sign * d, grad_q, grad_points
