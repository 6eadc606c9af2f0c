"""The guarded-pair rule: which (mark, part) pairs are guarded against self-occlusion.

A mark j not on part P is guarded against P when it lies behind P's plane as seen from
the desired camera (the side away from it; the planned path keeps facing every part from
that side): then P's plate can come between the camera and mark j (paper sec. 3.2, the
occlusion constraint). One rule for the true plates (the scenario's ground truth, its
``guarded_pairs: auto``) and for the reconstruction (what the planner guards).
"""

from __future__ import annotations

import numpy as np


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
