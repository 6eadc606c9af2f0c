"""The true camera: what a perfect pinhole camera sees of the scenario's marks.

Ground truth that the method never sees: the exact projection of the true mark centres
(a loop adds the camera's pixel noise to what it measures, :mod:`ivs_drake.core.pixel_noise`),
their depths, which marks are hidden by ray casting
against the target's plates and the workcell's obstacles and table, and how obliquely the
plates are seen. Used by the ideal
closed loop, by the Drake IdealCamera system and to judge plans.

The true camera is the scenario's TRUE camera (:class:`ivs_drake.scenario.TruthConfig`):
its intrinsics are scenario.true_intrinsics(), and it rides on the nominal camera frame C
with the mount error X_CC' (scenario.X_CC_true()): callers give the pose X_TC of the
nominal frame (the one the robot moves) and get the view of the true camera X_TC X_CC'.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ..core._checks import as_finite_array, as_points, check_rotation
from ..core.camera import (
    border_margin_unchecked,
    check_intrinsic_matrix,
    disk_touches_border,
    normalized_to_pixels_unchecked,
)
from ..core.obstacles import first_hit
from ..core.pose import invert_pose
from ..core.potentials import GuardedPairs
from ..core.raycast import Plate, RayCaster
from ..scenario import Scenario


def seen_whole(view) -> np.ndarray:
    """(n,) bool: each mark of a View in front of the camera, not hidden, and its whole disk
    inside the image (:func:`ivs_drake.core.camera.disk_touches_border` not): what a real
    camera's first image must show for a run to start."""
    return (view.depth > 0) & ~view.hidden & ~disk_touches_border(view.margin_px, view.radius_px)


@lru_cache(maxsize=4)
def exact_camera(scenario: Scenario) -> TrueCamera:
    """The scenario's true camera (exact projections: the ground truth, and the Drake
    IdealCamera's view, whose features get the noise of their frame), built once per
    scenario and shared: not to be modified."""
    return TrueCamera(scenario)


class View(NamedTuple):
    """One frame of the true camera (n marks, P guarded pairs).

    uv (n, 2) pixels (NaN for a mark behind the camera); depth (n,) Z in C, metres;
    hidden (n,) by ray casting; margin_px (n,) distance of each projection to the image
    border (negative outside, -inf behind); found (n,) what an ideal extractor finds
    (in front, inside the image, not hidden, and its disk's image area_px within the
    extractor's [vision.min_area_px, vision.max_area_px], as a rendered blob must be);
    view_angle_deg, the largest angle between a mark's plate normal and the mark-to-camera
    ray (90: seen edge-on); view_cos (n,) the cosine of that angle for each mark;
    radius_px (n,) the image radius of each mark's disk (f r / Z);
    occlusion_distance_px (P,) image distance of each guarded mark to its part (NaN
    when a mark is behind the camera); area_px (n,) the image area of each mark's disk,
    pi radius_px^2 cos(angle) (0 seen edge-on, from behind or behind the camera);
    hidden_by (n,) the index of what hides each hidden mark in scenario.occluder_names():
    a part (its own plate when seen from behind), else the workcell's obstacle or table
    (-1 when not hidden).
    """

    uv: np.ndarray
    depth: np.ndarray
    hidden: np.ndarray
    margin_px: np.ndarray
    found: np.ndarray
    view_angle_deg: float
    occlusion_distance_px: np.ndarray
    view_cos: np.ndarray
    radius_px: np.ndarray
    area_px: np.ndarray
    hidden_by: np.ndarray


class TrueCamera:
    """Projects the true marks from a nominal camera pose X_TC (in the target frame T).

    ``K`` (3, 3) is the TRUE camera's matrix, ``X_CC_true`` (4, 4) its pose in C.

    Args:
        scenario: marks, plates and the true camera (scenario.truth). The view is exact:
            the pixel noise (scenario.noise_px) is the measurement's, not the view's.

    Everything that does not move is validated and prepared here once (the ray caster of
    the marks and plates, the guarded pairs, the marks' plate normals), so that
    :meth:`view`, called at every video frame, runs unchecked kernels.
    """

    def __init__(self, scenario: Scenario):
        self.K = check_intrinsic_matrix(scenario.true_intrinsics().K)
        self.X_CC_true = scenario.X_CC_true()
        check_rotation(self.X_CC_true[:3, :3], "X_CC_true rotation")
        self.size = (scenario.camera.width_px, scenario.camera.height_px)
        self.p_TM = as_points(scenario.p_TM(), "p_TM", dim=3)
        self.plates = [Plate(name, vertices, normal) for name, (vertices, normal)
                       in zip(scenario.part_names(), scenario.plates())]
        self._ray_caster = RayCaster(self.p_TM, scenario.mark_part_index(), self.plates)
        # The workcell's obstacles and table, in T: a mark behind one is hidden too.
        self.obstacles = scenario.workcell.primitives(invert_pose(scenario.X_WT()))
        self.mark_part = self._ray_caster.mark_plate
        self.pairs, self.parts = scenario.guarded_pair_indices(), scenario.part_points()
        self.mark_normals = np.array([self.plates[k].normal for k in self.mark_part])
        self.radius_m = scenario.target.mark_radius_m
        self._f_radius = self.K[0, 0] * self.radius_m  # a mark's image radius is this / Z
        # The mount X_CC', None when it is the identity (no product to make per frame).
        self._mount = None if np.array_equal(self.X_CC_true, np.eye(4)) else self.X_CC_true
        self.area_range_px = (scenario.vision.min_area_px, scenario.vision.max_area_px)
        self._guarded = GuardedPairs(self.pairs, self.parts, len(self.p_TM)) if self.pairs \
            else None

    def view(self, X_TC) -> View:
        """The frame the true camera sees when the nominal camera frame is at X_TC (4, 4):
        depths, margins and angles are those of the true camera X_TC X_CC'.

        Raises ValueError when X_TC is not a finite pose (4, 4) with a rotation block.
        """
        X_TC = as_finite_array(X_TC, "X_TC", (4, 4))
        check_rotation(X_TC[:3, :3], "X_TC rotation")
        return self.view_unchecked(X_TC)

    def view_unchecked(self, X_TC) -> View:
        """:meth:`view` of a pose known to be valid (a finite (4, 4) array with a rotation
        block, e.g. from a Drake RigidTransform): unchecked, for every video frame."""
        if self._mount is not None:
            X_TC = X_TC @ self._mount
        R_TC, p_TC = X_TC[:3, :3], X_TC[:3, 3]
        segment = self.p_TM - p_TC  # camera to mark, in T
        p_CM = segment @ R_TC  # the marks in the true camera frame
        hidden, hidden_by = self._ray_caster.hidden(p_TC, segment)
        if self.obstacles:
            hidden, hidden_by = self._behind_obstacles(p_TC, hidden, hidden_by)
        depth = p_CM[:, 2]
        front = depth > 0
        all_front = bool(front.all())
        xy = p_CM[:, :2] / depth[:, None]
        if not all_front:
            xy[~front] = np.nan  # behind the camera
        uv = normalized_to_pixels_unchecked(xy, self.K)
        margin = border_margin_unchecked(uv, *self.size)
        # The cosine of the angle between each mark's plate normal and its ray to the camera.
        ray = -segment
        cos = (np.einsum("ij,ij->i", ray, self.mark_normals)
               / np.sqrt(np.einsum("ij,ij->i", ray, ray)))
        radius = self._f_radius / depth
        if all_front:
            occlusion = (self._guarded.distances(uv) if self._guarded is not None
                         else np.full(0, np.nan))
        else:
            margin[~front], radius[~front] = -np.inf, 0.0
            occlusion = np.full(len(self.pairs), np.nan)
        area = np.pi * radius**2 * np.minimum(np.maximum(cos, 0.0), 1.0)
        low, high = self.area_range_px
        found = front & (margin >= 0) & ~hidden & (area >= low) & (area <= high)
        view_angle_deg = math.degrees(math.acos(min(max(float(cos.min()), -1.0), 1.0)))
        return View(uv, depth, hidden, margin, found, view_angle_deg, occlusion, cos, radius,
                    area, hidden_by)

    def _behind_obstacles(self, p_TC, hidden, hidden_by):
        """(hidden, hidden_by) with the marks the workcell hides from the camera centre p_TC
        (3,): hidden_by P + k for the workcell's primitive k (P plates; a plate that hides
        a mark is named first)."""
        hit = first_hit(self.obstacles, p_TC, self.p_TM)
        behind = (hit >= 0) & ~hidden
        if not behind.any():
            return hidden, hidden_by
        hidden_by = hidden_by.copy()
        hidden_by[behind] = len(self.plates) + hit[behind]
        return hidden | behind, hidden_by
