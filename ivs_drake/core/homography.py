"""Projective homography of the reference plane between the desired and current images.

The homography G maps the desired image to the current one, in pixels (paper eqs. 9, 11)::

    alpha_j p_j = G p*_j + beta_j e,     e ~ A R_DC^T t  (the epipole in the current image),

with beta_j = 0 for the points of the reference plane Pi. It is returned scaled so that
H = A^-1 G A (eq. 11) is the Euclidean homography of eq. 12, H = R_DC^T - R_DC^T t n*^T:
its middle singular value is 1 and (H m*_j)_3 = Z_j / Z*_j > 0 on the plane's points
(docs/method.md sec. 4 and 9.1).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ._checks import as_points, same_count
from .camera import check_intrinsic_matrix, homogeneous

# Levi-Civita symbol e_abc: u . (v x w) = sum_abc e_abc u_a v_b w_c.
_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0


def estimate_homography(
    uv_star,
    uv,
    K,
    plane_idx=None,
    *,
    min_separation_px: float = 1e-6,
    collinear_tol: float = 1e-3,
    rank_tol: float = 1e-9,
) -> np.ndarray:
    """Projective homography G (3, 3), uv ~ G uv_star on the reference plane (eqs. 9, 11).

    Args:
        uv_star: (n, 2) pixel points in the desired image (frame D).
        uv: (n, 2) the same marks in the current image (frame C).
        K: (3, 3) intrinsic matrix A.
        plane_idx: indices of the marks on the reference plane Pi. ``None``: every mark
            is on Pi. With >= 4 indices: normalized DLT (Hartley) on those marks. With
            exactly 3 indices: the linearized algorithm for non-planar scenes (below),
            which needs at least 5 other marks (paper sec. 3.1).
        min_separation_px: two marks closer than this (pixels) in one image are repeated.
        collinear_tol: three plane marks whose triangle height is below this fraction of
            its longest side count as collinear.
        rank_tol: a linear system whose second smallest singular value is below this
            fraction of its largest has no unique solution (degenerate configuration).

    Returns:
        G (3, 3), scaled so that H = K^-1 G K has middle singular value 1 and
        (H m*_j)_3 > 0 on the plane marks.

    Three plane marks + off-plane marks (Malis & Chaumette's linearized algorithm,
    derived here). Let B* = [p*_1 p*_2 p*_3] and B = [p_1 p_2 p_3] hold the plane marks
    (homogeneous). Since G p*_i ~ p_i for i = 1..3, ``B^-1 G B* = D = diag(d)``: G is known
    up to the 2 ratios of d. In these projective bases, with q*_j = B*^-1 p*_j,
    q_j = B^-1 p_j and eps = B^-1 e, eq. 9 reads ``alpha_j q_j = d o q*_j + beta_j eps``
    (o: element-wise product): q_j, d o q*_j and eps are collinear, so

        det[q_j, d o q*_j, eps] = sum_{b != c} d_b eps_c (sum_a e_abc q_ja q*_jb) = 0,

    (e_abc: Levi-Civita), linear in the 6 products w_bc = d_b eps_c (b != c; the terms
    b = c vanish). Five off-plane marks give the 5 equations that fix w up to scale (the
    null vector of the stacked system; least squares with more marks). The rank-one
    structure w_bc = d_b eps_c then gives d linearly: within each column c, for the two
    rows b, b' != c, ``w_bc d_b' - w_b'c d_b = 0`` (3 equations, d = their null vector).
    Finally G = B diag(d) B*^-1. The computation runs on Hartley-normalized pixels.

    Raises:
        ValueError: NaN/inf, wrong or mismatched shapes, a singular K, bad plane_idx, too
        few marks, repeated marks, collinear plane marks, a degenerate configuration,
        plane marks on both sides of a camera.
    """
    uv_star = as_points(uv_star, "uv_star")
    uv = as_points(uv, "uv")
    same_count("uv_star", uv_star, "uv", uv)
    K = check_intrinsic_matrix(K)
    n = uv.shape[0]
    plane = _plane_indices(plane_idx, n)
    for name, points in (("uv_star", uv_star), ("uv", uv)):
        _check_distinct(points, name, min_separation_px)
    T_star, q_star = _hartley(uv_star)
    T, q = _hartley(uv)
    if plane.size >= 4:
        if plane.size == 4:
            for name, points in (("uv_star", q_star), ("uv", q)):
                _check_not_collinear(points[plane], name, collinear_tol)
        G_n = _dlt(q_star[plane], q[plane], rank_tol)
    else:
        off = np.setdiff1d(np.arange(n), plane)
        if off.size < 5:
            raise ValueError(
                "with 3 plane marks (plane_idx) the linearized algorithm needs at least 5 "
                f"marks off the plane, got {off.size}"
            )
        for name, points in (("uv_star", q_star), ("uv", q)):
            _check_not_collinear(points[plane], name, collinear_tol)
        G_n = _three_plane_points(q_star, q, plane, off, rank_tol)
    G = np.linalg.solve(T, G_n @ T_star)
    return _scale_and_sign(G, K, uv_star[plane])


def _plane_indices(plane_idx, n: int) -> np.ndarray:
    """Validated, sorted plane indices (m,) with 3 <= m <= n (all marks when None)."""
    if plane_idx is None:
        if n < 4:
            raise ValueError(f"uv needs at least 4 coplanar points for the DLT, got {n}")
        return np.arange(n)
    idx = np.asarray(plane_idx)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"plane_idx must be a 1-D sequence of integers, got {plane_idx!r}")
    if np.any(idx < 0) or np.any(idx >= n):
        raise ValueError(f"plane_idx {idx.tolist()} out of range for {n} points")
    if np.unique(idx).size != idx.size:
        raise ValueError(f"plane_idx holds repeated indices: {idx.tolist()}")
    if idx.size < 3:
        raise ValueError(
            f"plane_idx needs at least 3 points on the plane (4 for the DLT), got {idx.size}"
        )
    return np.sort(idx)


def _check_distinct(points: np.ndarray, name: str, min_separation_px: float) -> None:
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    d[np.diag_indices_from(d)] = np.inf
    if np.min(d) < min_separation_px:
        i, j = np.unravel_index(np.argmin(d), d.shape)
        raise ValueError(f"{name} holds repeated points: marks {min(i, j) + 1} and "
                         f"{max(i, j) + 1} (1-based, the paper's numbering)")


def _check_not_collinear(points: np.ndarray, name: str, tol: float) -> None:
    """Raise if 3 of the (m, 2) points lie on a line (height < tol * longest side)."""
    for tri in combinations(range(points.shape[0]), 3):
        a, b, c = points[list(tri)]
        area2 = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        side = max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b))
        if area2 < tol * side**2:
            raise ValueError(f"{name}: plane points {list(tri)} are collinear (degenerate DLT)")


def _hartley(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Similarity T (3, 3) moving the centroid to 0 and the mean distance to sqrt(2)."""
    centroid = points.mean(axis=0)
    scale = np.sqrt(2.0) / np.mean(np.linalg.norm(points - centroid, axis=1))
    T = np.array([[scale, 0.0, -scale * centroid[0]], [0.0, scale, -scale * centroid[1]],
                  [0.0, 0.0, 1.0]])
    return T, (points - centroid) * scale


def _null_vector(A: np.ndarray, rank_tol: float, what: str) -> np.ndarray:
    """Unit null vector of A (m, k), m >= k - 1, raising if it is not unique."""
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    if s[A.shape[1] - 2] < rank_tol * s[0]:
        raise ValueError(f"{what}: degenerate configuration, no unique solution")
    return Vt[-1]


def _dlt(q_star: np.ndarray, q: np.ndarray, rank_tol: float) -> np.ndarray:
    """DLT homography (3, 3) with q ~ G q_star, from (m, 2) normalized points, m >= 4."""
    X = homogeneous(q_star)
    zero = np.zeros_like(X)
    rows_u = np.hstack([zero, -X, q[:, 1:2] * X])  # (G X) x q = 0, first two components
    rows_v = np.hstack([X, zero, -q[:, 0:1] * X])
    A = np.vstack([rows_u, rows_v])
    what = "plane points for the DLT (collinear?)"
    return _null_vector(A, rank_tol, what).reshape(3, 3)


def _three_plane_points(q_star, q, plane, off, rank_tol: float) -> np.ndarray:
    """Homography (3, 3) from 3 plane marks and >= 5 off-plane marks (see the docstring)."""
    B_star = homogeneous(q_star[plane]).T
    B = homogeneous(q[plane]).T
    Qs = np.linalg.solve(B_star, homogeneous(q_star[off]).T).T  # q*_j, (m, 3)
    Qc = np.linalg.solve(B, homogeneous(q[off]).T).T  # q_j, (m, 3)
    C = np.einsum("abc,ja,jb->jbc", _LEVI_CIVITA, Qc, Qs)  # coefficient of d_b eps_c
    pairs = [(b, c) for b in range(3) for c in range(3) if b != c]
    A = np.stack([C[:, b, c] for b, c in pairs], axis=1)
    w = _null_vector(A, rank_tol, "marks off the plane (linearized algorithm)")
    W = np.zeros((3, 3))
    for (b, c), value in zip(pairs, w):
        W[b, c] = value
    rows = []
    for c in range(3):
        b, b2 = [r for r in range(3) if r != c]
        row = np.zeros(3)
        row[b2], row[b] = W[b, c], -W[b2, c]
        rows.append(row)
    d = _null_vector(np.array(rows), rank_tol, "plane scale factors (linearized algorithm)")
    return B @ np.diag(d) @ np.linalg.inv(B_star)


def _scale_and_sign(G: np.ndarray, K: np.ndarray, uv_star_plane: np.ndarray) -> np.ndarray:
    """Scale G so that sigma_2(K^-1 G K) = 1 and (H m*_j)_3 > 0 on the plane marks."""
    H = np.linalg.solve(K, G @ K)
    H = H / np.linalg.svd(H, compute_uv=False)[1]
    depth_ratio = (np.linalg.solve(K, homogeneous(uv_star_plane).T).T @ H.T)[:, 2]
    if np.all(depth_ratio < 0):
        H = -H
    elif not np.all(depth_ratio > 0):
        raise ValueError(
            "the plane points are not all in front of both cameras under the estimated "
            f"homography (depth ratios {np.round(depth_ratio, 6).tolist()})"
        )
    return K @ H @ np.linalg.inv(K)
