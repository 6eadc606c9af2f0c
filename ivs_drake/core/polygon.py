"""Signed distance from image points to the convex hull of other image points.

The image of a part P of the object is the convex hull of the images of its marks
(paper sec. 3.5.2, docs/method.md sec. 5 and 9.5). The occlusion potential needs the signed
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

import math
from functools import lru_cache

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
    return np.asarray(hull_of_list((points / _safe_scale(points)).tolist()), dtype=np.intp)


def _safe_scale(points: np.ndarray) -> float:
    """1, or the power of two that brings the largest |coordinate| into [1, 2) when it is
    outside [2**-200, 2**200] (hull_of_list's products could over- or underflow)."""
    big = float(np.abs(points).max(initial=0.0))
    if big == 0.0 or 2.0**-200 <= big <= 2.0**200:
        return 1.0
    return math.ldexp(1.0, math.frexp(big)[1] - 1)


def hull_of_list(pts: list) -> list[int]:
    """Hull indices (positive orientation) of finite points given as a list of [x, y].

    Unchecked kernel of :func:`convex_hull_indices` (plain Python: for the few points of a
    part it is several times faster than numpy). Raises ValueError if all points coincide.
    Its orientation test multiplies coordinates: they must be within 2**-200..2**200 in
    magnitude (or 0); the checked functions scale them.
    """
    order = sorted(range(len(pts)), key=pts.__getitem__)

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

    hull = half(order)[:-1] + half(reversed(order))[:-1]
    if len(hull) == 2 and pts[hull[0]] == pts[hull[1]]:
        raise ValueError("points: all points coincide, their hull is degenerate")
    return hull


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


# Below this many (query, edge) pairs plain Python beats numpy's per-call overhead (7 queries
# x 4 edges: 33 us against 99 us, measured); above it the vectorized kernel wins.
_PYTHON_KERNEL_MAX_PAIRS = 64


def signed_distances_to_hull(q, points):
    """Batch form of :func:`signed_distance_to_hull`: k points q (k, 2) against one hull.

    Vectorized over the (query, edge) pairs for large batches. Returns delta (k,), grad_q (k, 2) and
    grad_points (k, m, 2).
    """
    q = as_points(q, "q")
    points = as_points(points, "points", min_count=2)
    scale = _safe_scale(points)
    if scale != 1.0:  # distances scale with the points, gradients do not
        delta, grad_q, grad_points = signed_distances_to_hull(q / scale, points / scale)
        with np.errstate(over="ignore"):
            return delta * scale, grad_q, grad_points
    edges = hull_edges(hull_of_list(points.tolist()))
    if q.shape[0] * len(edges) <= _PYTHON_KERNEL_MAX_PAIRS:
        table = np.array(nearest_edges(q.tolist(), points.tolist(), edges))
        delta, grad_q, t = table[:, 0], table[:, 1:3], table[:, 5]
        index_a, index_b = table[:, 3].astype(np.intp), table[:, 4].astype(np.intp)
    else:
        delta, grad_q, index_a, index_b, t = _nearest_edges_numpy(q, points, edges)
    rows = np.arange(q.shape[0])
    grad_points = np.zeros((q.shape[0], points.shape[0], 2))
    grad_points[rows, index_a] = -(1.0 - t)[:, None] * grad_q
    grad_points[rows, index_b] = -t[:, None] * grad_q
    return delta, grad_q, grad_points


def hull_edges(hull: list[int]) -> list[tuple[int, int]]:
    """Edges (a, b) of a hull given by its vertex indices; a single edge for a segment."""
    return list(zip(hull, hull[1:] + hull[:1])) if len(hull) >= 3 else [(hull[0], hull[1])]


def nearest_edges(q: list, pts: list, edges: list[tuple[int, int]]) -> list[tuple]:
    """Unchecked plain-Python kernel for a few queries, used by the occlusion potential.

    Args:
        q: list of [x, y] query points; pts: list of [x, y] points; edges: from
            :func:`hull_edges` on the hull of ``pts``.

    Returns:
        per query, (delta, g_x, g_y, a, b, t): the signed distance, g = d delta / d q, and
        the nearest edge [pts[a], pts[b]] with the parameter t of the closest point, so that
        d delta / d pts[a] = -(1 - t) g and d delta / d pts[b] = -t g.

    Squared lengths must stay in the float range: a hull so large (or small) that they
    would not (pixels of 1e300, from a focal length of 1e303 px) is first scaled by a power
    of two (exact), and a query so far that its squared distance overflows is measured with
    ``hypot`` to the nearest vertex (at that distance the hull is a point). ValueError on
    inf/NaN coordinates (without it, no edge is ever nearer than inf: no answer at all).
    """
    geometry = []
    for ia, ib in edges:
        (ax, ay), (bx, by) = pts[ia], pts[ib]
        ex, ey = bx - ax, by - ay
        e2 = ex * ex + ey * ey
        if not _TINY < e2 < _HUGE:  # over- or underflow (or NaN)
            return _nearest_edges_rescaled(q, pts, edges)
        geometry.append((ia, ib, ax, ay, ex, ey, 1.0 / e2))
    is_polygon = len(edges) >= 3
    out = []
    for qx, qy in q:
        best = math.inf
        inside = is_polygon
        for ia, ib, ax, ay, ex, ey, inv_e2 in geometry:
            wx, wy = qx - ax, qy - ay
            if ex * wy - ey * wx <= 0.0:
                inside = False
            t = (wx * ex + wy * ey) * inv_e2
            t = 0.0 if t < 0.0 else min(t, 1.0)
            dx, dy = wx - t * ex, wy - t * ey
            d2 = dx * dx + dy * dy
            if d2 < best:
                best, nearest = d2, (ia, ib, t, dx, dy, ex, ey, inv_e2)
        if not best < _HUGE:  # the squared distances overflow (or are NaN)
            out.append(_far_query(qx, qy, geometry))
            continue
        ia, ib, t, dx, dy, ex, ey, inv_e2 = nearest
        d = math.sqrt(best)
        sign = -1.0 if inside else 1.0
        if d > 0.0:
            gx, gy = sign * dx / d, sign * dy / d
        else:  # on the boundary: the outward normal of the edge
            norm = math.sqrt(inv_e2)
            gx, gy = ey * norm, -ex * norm
        out.append((sign * d, gx, gy, ia, ib, t))
    return out


# Squared lengths kept inside (_TINY, _HUGE) never over- or underflow in nearest_edges.
_HUGE, _TINY = 2.0**900, 2.0**-900


def _nearest_edges_rescaled(q: list, pts: list, edges: list[tuple[int, int]]) -> list[tuple]:
    """:func:`nearest_edges` with every coordinate divided by a power of two near the
    largest of the hull's (a hull of squared edge lengths out of the float range)."""
    coords = [abs(v) for point in (*q, *pts) for v in point]
    if not all(map(math.isfinite, coords)):
        raise ValueError("nearest_edges: coordinates must be finite (got inf or NaN)")
    big = max(abs(v) for point in pts for v in point)
    scale = math.ldexp(1.0, math.frexp(big)[1] - 1)  # big / scale in [1, 2)
    if scale == 1.0 or big == 0.0:  # an edge of length ~0 relative to its coordinates
        raise ValueError("nearest_edges: a hull edge has (relative) length ~0")
    out = nearest_edges([[x / scale, y / scale] for x, y in q],
                        [[x / scale, y / scale] for x, y in pts], edges)
    return [(d * scale, gx, gy, a, b, t) for d, gx, gy, a, b, t in out]


def _far_query(qx: float, qy: float, geometry: list) -> tuple:
    """nearest_edges' answer for a query whose squared distances overflow: the nearest
    vertex by ``hypot`` (the hull is a point at that distance; the query is outside)."""
    best = None
    for ia, ib, ax, ay, ex, ey, _ in geometry:
        for t, px, py in ((0.0, ax, ay), (1.0, ax + ex, ay + ey)):
            d = math.hypot(qx - px, qy - py)
            if best is None or d < best[0]:
                best = (d, qx - px, qy - py, ia, ib, t)
    d, wx, wy, ia, ib, t = best
    if not math.isfinite(d):
        raise ValueError("nearest_edges: coordinates must be finite (got inf or NaN, or a "
                         "distance beyond the float range)")
    w = max(abs(wx), abs(wy))  # d > 0 here
    norm = math.hypot(wx / w, wy / w)
    return (d, wx / w / norm, wy / w / norm, ia, ib, t)


def _nearest_edges_numpy(q: np.ndarray, points: np.ndarray, edges: list[tuple[int, int]]):
    """:func:`nearest_edges` vectorized over (query, edge), returning arrays.

    Returns delta (k,), grad_q (k, 2), index_a (k,), index_b (k,), t (k,).
    """
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(points))):
        raise ValueError("nearest_edges: coordinates must be finite (got inf or NaN)")
    big = np.abs(points).max()
    if not _TINY ** 0.5 < big < _HUGE ** 0.25:  # a square could over- or underflow: rescale
        scale = math.ldexp(1.0, math.frexp(big)[1] - 1)  # big / scale in [1, 2)
        if scale == 1.0 or big == 0.0:
            raise ValueError("nearest_edges: a hull edge has (relative) length ~0")
        delta, grad_q, index_a, index_b, t = _nearest_edges_numpy(q / scale, points / scale,
                                                                  edges)
        with np.errstate(over="ignore"):  # beyond the float range: inf
            return delta * scale, grad_q, index_a, index_b, t
    ia, ib = (np.array(column, dtype=np.intp) for column in zip(*edges))
    ax, ay = points[ia, 0], points[ia, 1]
    ex, ey = points[ib, 0] - ax, points[ib, 1] - ay
    inv_e2 = 1.0 / (ex * ex + ey * ey)
    with np.errstate(over="ignore", invalid="ignore"):  # far queries: redone below
        wx = q[:, 0:1] - ax
        wy = q[:, 1:2] - ay
        t = np.minimum(np.maximum((wx * ex + wy * ey) * inv_e2, 0.0), 1.0)
        dx = wx - t * ex
        dy = wy - t * ey
        d2 = dx * dx + dy * dy
        rows = np.arange(q.shape[0])
        j = d2.argmin(axis=1)
        d = np.sqrt(d2[rows, j])
        sign = np.ones(q.shape[0])
        if len(edges) >= 3:
            sign[(ex * wy - ey * wx).min(axis=1) > 0] = -1.0
    grad_q = np.empty(q.shape)
    on_boundary = d == 0
    scale = sign / np.where(on_boundary, 1.0, d)
    grad_q[:, 0] = dx[rows, j] * scale
    grad_q[:, 1] = dy[rows, j] * scale
    if on_boundary.any():  # the outward normal of the edge
        jb = j[on_boundary]
        norm = np.sqrt(inv_e2[jb])
        grad_q[on_boundary, 0] = ey[jb] * norm
        grad_q[on_boundary, 1] = -ex[jb] * norm
    delta, index_a, index_b, t = sign * d, ia[j], ib[j], t[rows, j]
    far = ~(d2[rows, j] < _HUGE)  # squared distances overflow: see nearest_edges
    if far.any():
        geometry = list(zip(ia, ib, ax, ay, ex, ey, inv_e2, strict=True))
        for k in np.flatnonzero(far):
            delta[k], grad_q[k, 0], grad_q[k, 1], index_a[k], index_b[k], t[k] = _far_query(
                q[k, 0], q[k, 1], geometry)
    return delta, grad_q, index_a, index_b, t


@lru_cache(maxsize=16)
def _pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    """(ia, ib): every pair a < b of m points (np.triu_indices(m, 1)), read only."""
    ia, ib = np.triu_indices(m, 1)
    ia.flags.writeable = ib.flags.writeable = False
    return ia, ib


def signed_distances_batch(q, points) -> np.ndarray:
    """Signed distances (N, k) of k query points to the hull of m points, in N images.

    The batch form of :func:`signed_distances_to_hull` (distances only), unchecked, for
    checking many configurations of a path at once. Args: q (N, k, 2), points (N, m, 2).

    No hull is built: outside the hull, the distance to it is the smallest distance to
    any segment between two of the points (every such segment lies in the hull and the
    hull's edges are among them); inside, it is minus the distance to the nearest hull
    edge, the pairs (a, b) with every other point on one side of the line a-b. With
    m = 2, or collinear points, the hull is a segment and the distance is >= 0.
    """
    q, points = np.asarray(q, dtype=float), np.asarray(points, dtype=float)
    m = points.shape[1]
    ia, ib = _pairs(m)
    # The coordinates apart (x, y): the sums over them are written out, the same numbers
    # as the sums over a last axis of two.
    px, py, qx, qy = points[..., 0], points[..., 1], q[..., 0], q[..., 1]
    ax, ay = px[:, ia], py[:, ia]                                   # (N, E)
    ex, ey = px[:, ib] - ax, py[:, ib] - ay
    e2 = np.maximum(ex * ex + ey * ey, 1e-300)
    wx, wy = qx[:, :, None] - ax[:, None], qy[:, :, None] - ay[:, None]   # (N, k, E)
    ex_, ey_ = ex[:, None], ey[:, None]
    t = np.clip((wx * ex_ + wy * ey_) / e2[:, None], 0.0, 1.0)
    dx, dy = wx - t * ex_, wy - t * ey_
    d = np.sqrt(dx * dx + dy * dy)                                  # (N, k, E)
    # The side of every point c of the part, and of every query, of each line a-b.
    cx, cy = px[:, None, :] - ax[:, :, None], py[:, None, :] - ay[:, :, None]   # (N, E, m)
    side = ex[:, :, None] * cy - ey[:, :, None] * cx
    scale = np.sqrt(e2)[:, :, None] * np.abs(points).max(axis=(1, 2))[:, None, None]
    tol = 1e-12 * np.maximum(scale, 1e-300)
    left, right = (side >= -tol).all(axis=2), (side <= tol).all(axis=2)  # (N, E)
    on_hull = (left ^ right) & (m >= 3)
    q_side = ex_ * wy - ey_ * wx                                    # (N, k, E)
    interior = np.where(left[:, None], q_side > 0, q_side < 0)
    inside = (on_hull.any(axis=1)[:, None]
              & np.where(on_hull[:, None], interior, True).all(axis=2))
    boundary = np.where(on_hull[:, None], d, np.inf).min(axis=2)
    return np.where(inside, -boundary, d.min(axis=2))
