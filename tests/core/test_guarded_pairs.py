"""The guarded-pair rule on synthetic planes: a mark behind another part's plane, as the
camera sees it, whatever the normals' orientation."""

import numpy as np

from ivs_drake.core.guarded_pairs import pairs_behind_planes

# The camera at z = -1 looks along +z at two planes: part 0 at z = 0, part 1 at z = 0.5.
P_CAMERA = np.array([0.0, 0.0, -1.0])
CENTROIDS = np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.5]])
NORMALS = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])  # one away from, one toward it
# Marks: on part 0 (z 0), on part 1 (z 0.5), on none at z 0.2 and at z 1.
P_M = np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.5], [0.2, 0.2, 0.2], [-0.1, 0.0, 1.0]])
MARK_PART = np.array([0, 1, -1, -1])


def test_marks_behind_another_parts_plane_are_guarded():
    expected = [(1, 0), (2, 0), (3, 0), (3, 1)]
    assert pairs_behind_planes(P_M, MARK_PART, CENTROIDS, NORMALS, P_CAMERA) == expected
    assert pairs_behind_planes(P_M, MARK_PART, CENTROIDS, -NORMALS, P_CAMERA) == expected
    # Seen from the other side (a camera at z = 2), the other marks are behind.
    assert pairs_behind_planes(P_M, MARK_PART, CENTROIDS, NORMALS, np.array([0, 0, 2.0])) \
        == [(0, 1), (2, 1)]


def test_parts_without_a_plane_and_the_depth_threshold():
    assert pairs_behind_planes(P_M, MARK_PART, CENTROIDS, NORMALS, P_CAMERA,
                               has_plane=np.array([True, False])) == [(1, 0), (2, 0), (3, 0)]
    assert pairs_behind_planes(P_M, MARK_PART, CENTROIDS, NORMALS, P_CAMERA,
                               min_depth=0.6) == [(3, 0)]
