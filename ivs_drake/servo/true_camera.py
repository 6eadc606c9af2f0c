"""The true camera: what a perfect pinhole camera sees of the scenario's marks.

Ground truth that the method never sees: the projection of the true mark centres
(optionally with pixel noise), their depths, which marks are hidden by ray casting
against the target's plates, and how obliquely the plates are seen. Used by the ideal
closed loop, by the Drake IdealCamera system and to judge plans.

The true camera is the scenario's TRUE camera (:class:`ivs_drake.scenario.TruthConfig`):
its intrinsics are scenario.true_intrinsics(), and it rides on the nominal camera frame C
with the mount error X_CC' (scenario.X_CC_true()): callers give the pose X_TC of the
nominal frame (the one the robot moves) and get the view of the true camera X_TC X_CC'.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.camera import border_margin, project
from ..core.pose import invert_pose, transform_points
from ..core.potentials import occlusion_distances
from ..core.raycast import Plate, hidden_marks
from ..scenario import Scenario

#: A mark's disk closer than this to the border (pixels, beyond its image radius) touches
#: it: a real extractor drops a blob cut by the border.
BORDER_TOUCH_PX = 1.5


def seen_whole(view) -> np.ndarray:
    """(n,) bool: each mark of a View in front of the camera, not hidden, and its whole disk
    inside the image (its centre at least its image radius plus BORDER_TOUCH_PX from the
    border): what a real camera's first image must show for a run to start."""
    return (view.depth > 0) & ~view.hidden & (view.margin_px >= view.radius_px + BORDER_TOUCH_PX)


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
    hidden_by (n,) the index of the part hiding each hidden mark (its own plate when seen
    from behind; -1 when not hidden).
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
        scenario: marks, plates, the true camera (scenario.truth) and noise_px.
        rng: the generator of the pixel noise (scenario.noise_px; none when 0).
    """

    def __init__(self, scenario: Scenario, rng: np.random.Generator | None = None):
        self.K = scenario.true_intrinsics().K
        self.X_CC_true = scenario.X_CC_true()
        self.size = (scenario.camera.width_px, scenario.camera.height_px)
        self.p_TM = scenario.p_TM()
        self.mark_part = scenario.mark_part_index()
        self.plates = [Plate(name, vertices, normal) for name, (vertices, normal)
                       in zip(scenario.part_names(), scenario.plates())]
        self.pairs, self.parts = scenario.guarded_pair_indices(), scenario.part_points()
        self.noise_px = scenario.noise_px
        self.rng = np.random.default_rng(scenario.noise_seed) if rng is None else rng
        self.mark_normals = np.array([self.plates[k].normal for k in self.mark_part])
        self.radius_m = scenario.target.mark_radius_m
        self.area_range_px = (scenario.vision.min_area_px, scenario.vision.max_area_px)

    def view(self, X_TC) -> View:
        """The frame the true camera sees when the nominal camera frame is at X_TC (4, 4):
        depths, margins and angles are those of the true camera X_TC X_CC'."""
        X_TC = np.asarray(X_TC, dtype=float) @ self.X_CC_true
        p_CM = transform_points(invert_pose(X_TC), self.p_TM)
        hidden, hidden_by = hidden_marks(X_TC[:3, 3], self.p_TM, self.mark_part, self.plates)
        depth = p_CM[:, 2]
        front = depth > 0
        uv = np.full((len(depth), 2), np.nan)
        if front.any():
            uv[front] = project(p_CM[front], self.K)
        if self.noise_px > 0:
            uv[front] += self.rng.normal(scale=self.noise_px, size=(int(front.sum()), 2))
        margin = np.full(len(depth), -np.inf)
        if front.any():
            margin[front] = border_margin(uv[front], *self.size)
        ray = X_TC[:3, 3] - self.p_TM
        cos = np.einsum("ij,ij->i", ray, self.mark_normals) / np.linalg.norm(ray, axis=1)
        occlusion = (occlusion_distances(uv, self.pairs, self.parts) if front.all() and self.pairs
                     else np.full(len(self.pairs), np.nan))
        radius = np.where(front, self.K[0, 0] * self.radius_m / np.abs(depth), 0.0)
        area = np.pi * radius**2 * np.clip(cos, 0.0, 1.0)
        low, high = self.area_range_px
        found = front & (margin >= 0) & ~hidden & (area >= low) & (area <= high)
        return View(uv, depth, hidden, margin, found,
                    float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max()), occlusion,
                    cos, radius, area, hidden_by)
