"""The set-up's pieces (:func:`ivs_drake.drake.prepare.prepare_run` runs them in order):
what the diagram is built with (:class:`RunSetup`), the TRUE camera's scene and images
(:func:`true_scene_camera`, :func:`true_camera_image`), the video's frame 0
(:func:`first_image`) and the exact camera (:func:`exact_camera`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from ..core.features import extract_blobs, match_marks
from ..core.pixel_noise import with_frame_noise
from ..core.pose import invert_pose
from ..scenario import Scenario
from ..servo.planning import PlannedTask
from ..servo.true_camera import exact_camera
from .camera import SceneCamera, render_scene


@dataclass
class RunSetup:
    """What the diagram is built with.

    q_initial, q_desired: (6,) the arm's joints at the initial and desired camera poses;
    X_WC_initial, X_WC_desired: (4, 4) those poses in W (the nominal camera frame C).
    s_star: (n, 2) the taught image (pixels); Z_star: (n,) its true depths (metres: the
    classic laws' best case). s_initial: (n, 2) the first image's features (NaN where not
    found), found_initial: (n,) bool. task: the plan (the planned law with every mark in
    the first image) or None. images: rendered mode's "desired" colour image (H, W, 4).
    """

    q_initial: np.ndarray
    q_desired: np.ndarray
    X_WC_initial: np.ndarray
    X_WC_desired: np.ndarray
    s_star: np.ndarray
    Z_star: np.ndarray
    s_initial: np.ndarray
    found_initial: np.ndarray
    task: PlannedTask | None = None
    images: dict = field(default_factory=dict)


def first_image(scenario: Scenario, X_WT, q_initial, X_WC_initial,
                scene: SceneCamera | None, *, rendered: bool):
    """(rgba (H, W, 4) or None, s (n, 2), found (n,)): the video's frame 0, the arm at the
    joints q_initial (6,) that put the camera at X_WC_initial (4, 4, in W): rendered, the
    image rendered in ``scene`` (or, with q_initial None, by a free camera at
    X_WC_initial) and its blobs matched to the true projections; else (ideal mode, rgba
    None) the projections; with frame 0's pixel noise
    (:func:`ivs_drake.core.pixel_noise.frame_noise`), as the diagram's FeatureExtractor
    and IdealCamera draw it."""
    view = exact_camera(scenario).view(invert_pose(X_WT) @ X_WC_initial)
    if rendered:
        return true_camera_image(scenario, X_WT, np.nan_to_num(view.uv, nan=-1e6),
                                 q=q_initial, X_WC=X_WC_initial, noise_frame=0, scene=scene)
    uv = with_frame_noise(view.uv, scenario.noise_seed, 0, scenario.noise_px)
    return None, np.where(view.found[:, None], uv, np.nan), view.found


def true_scene_camera(scenario: Scenario, X_WT) -> SceneCamera:
    """The TRUE camera (scenario.truth: intrinsics, mount X_CC') on the arm, with the
    target at X_WT (4, 4): the scene the set-up renders its images in."""
    return SceneCamera(scenario, X_WT, X_WBase=RigidTransform(scenario.robot.X_WBase.X()),
                       intrinsics=scenario.true_intrinsics(), X_PC=scenario.X_CC_true(),
                       engine=scenario.truth.renderer)


def true_camera_image(scenario, X_WT, expected_uv, *, q=None, X_WC=None, noise_frame=None,
                      scene: SceneCamera | None = None):
    """(rgba (H, W, 4), uv (n, 2), found (n,)): the colour image the TRUE camera
    (scenario.truth: intrinsics, mount X_CC') renders with the arm at the joints q (in
    ``scene``, :func:`true_scene_camera`, made here if None), or, with no arm, with the
    nominal camera frame at X_WC (4, 4); and the marks found in it, matched to expected_uv
    (n, 2) as the run's feature extractor matches its first frame (blobs touching the
    border dropped). With ``noise_frame`` (a frame index, or
    :data:`ivs_drake.core.pixel_noise.TAUGHT_FRAME`) the centroids get that frame's pixel
    noise (as the run's FeatureExtractor's: in the blobs' order, before matching). Raises
    ValueError for a mark behind the camera."""
    if q is not None:
        scene = true_scene_camera(scenario, X_WT) if scene is None else scene
        rgba = scene.render_color(q)
    else:
        rgba, _ = render_scene(scenario, X_WT, X_WC=np.asarray(X_WC) @ scenario.X_CC_true(),
                               intrinsics=scenario.true_intrinsics(),
                               engine=scenario.truth.renderer)
    v = scenario.vision
    blobs = extract_blobs(rgba, threshold=v.threshold_gray, min_area_px=v.min_area_px,
                          max_area_px=v.max_area_px)
    uv = blobs.uv[~blobs.touches_border]
    if noise_frame is not None:
        uv = with_frame_noise(uv, scenario.noise_seed, noise_frame, scenario.noise_px)
    uv, found = match_marks(uv, expected_uv, gate_px=v.gate_px)
    return rgba, uv, found
