"""The guarded-pair rule: which (mark, part) pairs are guarded against self-occlusion.

A mark j not on part P is guarded against P when it lies behind P's plane as seen from
the desired camera (the side away from it; the planned path keeps facing every part from
that side): then P's plate can come between the camera and mark j (paper sec. 3.2, the
occlusion constraint). One rule for the true plates (the scenario's ground truth, its
``guarded_pairs: auto``) and for the reconstruction (what the planner guards).
"""

from __future__ import annotations

import numpy as np

from .prediction import prediction_m_star


def pairs_behind_planes(p_M, mark_part, centroids, normals, p_camera, *, has_plane=None,
                        min_depth: float = 0.0) -> list[tuple[int, int]]:
    """The guarded pairs (0-based (mark j, part p)), in (j, p) order.

    Args:
        p_M: (n, 3) the marks, in any frame F (metres, or d* units for a reconstruction).
        mark_part: (n,) each mark's part index (-1, or any index not a part: on none).
        centroids, normals: (P, 3) each part's plane, a point of it and its normal, in F
            (either orientation: the side is the camera's).
        p_camera: (3,) the desired camera's centre in F.
        has_plane: (P,) bool, the parts that have a plane (None: all): the others guard
            nothing.
        min_depth: how far behind the plane a mark must be (p_M's units; 0: any distance).
    """
    planes = range(len(normals)) if has_plane is None else np.flatnonzero(has_plane)
    side = {int(p): np.sign(normals[p] @ (p_camera - centroids[p])) for p in planes}
    return [(j, p) for j in range(len(p_M)) for p in side
            if mark_part[j] != p and side[p] * (normals[p] @ (p_M[j] - centroids[p]))
            < -min_depth]


def part_planes(recon, K, part_points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each part's plane in D, in d* units, from the reconstruction alone (eq. 16).

    X_j / d* = rho*_j m*_j; a plane is fitted (least squares) to each part with >= 3 marks
    and its unit normal oriented toward the desired camera (the origin of D).

    Returns:
        normals (P, 3), centroids (P, 3) and has_plane (P,) bool (False for parts of fewer
        than 3 marks or collinear marks, whose normal is then zero).
    """
    X = recon.rho_star[:, None] * prediction_m_star(recon, K)
    normals, centroids = np.zeros((len(part_points), 3)), np.zeros((len(part_points), 3))
    has_plane = np.zeros(len(part_points), dtype=bool)
    for p, marks in enumerate(part_points):
        pts = X[list(marks)]
        centroids[p] = pts.mean(axis=0)
        if len(pts) < 3:
            continue
        _, sv, Vt = np.linalg.svd(pts - centroids[p])
        if sv[1] <= 1e-9 * max(sv[0], 1e-300):
            continue
        n = Vt[2] if centroids[p] @ Vt[2] < 0 else -Vt[2]
        normals[p], has_plane[p] = n, True
    return normals, centroids, has_plane


def auto_guarded_pairs(recon, K, part_points, min_depth: float = 0.0) -> list[tuple[int, int]]:
    """The (mark, part) pairs to guard, from the reconstruction (guarded_pairs: auto): the
    rule of :func:`pairs_behind_planes` on the reconstructed
    marks and part planes (:func:`part_planes`, the desired camera at the origin of D).
    ``min_depth`` (d* units): how far behind the plane a mark must be (0: any distance).
    Parts without a plane (fewer than 3 marks) guard nothing.
    """
    normals, centroids, has_plane = part_planes(recon, K, part_points)
    X = recon.rho_star[:, None] * prediction_m_star(recon, K)
    owner = np.full(len(X), -1)
    for p, marks in enumerate(part_points):
        owner[list(marks)] = p
    return pairs_behind_planes(X, owner, centroids, normals, np.zeros(3),
                               has_plane=has_plane, min_depth=min_depth)
