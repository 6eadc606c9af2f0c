"""The scenario's ``vision`` and ``truth`` sections: the feature extraction, and how the
real camera differs from the model the method uses."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .choices import RENDERERS, Renderer
from .typed_yaml import FieldError, short
from .types import Vec3, check_positive

FOCAL_SCALE_RANGE = (0.5, 2.0)  # truth.focal_scale


@dataclass(frozen=True)
class VisionConfig:
    """Feature extraction (OpenCV): marks are the regions brighter than threshold_gray
    (0-255) with an area in [min_area_px, max_area_px]; a mark is matched to the blob
    nearest its predicted position within gate_px, or reported missing. (The ideal camera
    loses a mark whose disk's image area pi r^2 cos(angle) is outside the same range.)

    What the method assumes of its measurements, to judge the reconstruction
    (:func:`ivs_drake.core.reconstruction.check_reconstruction`, :meth:`Scenario.reconstruction_check`):
    centroid_sigma_px, the error of a centroid per coordinate (px, > 0; model errors such
    as a 10 % focal error included: they cost about 0.3 px of reprojection error) without
    pixel noise, hypot(centroid_sigma_px, noise_px) with it; a reconstruction is refused
    when its RMS reprojection error is more than that noise explains, or when the relative
    standard deviation of some rho*_j at that noise exceeds max_depth_error (a fraction,
    in (0, 10]; e.g. a near-pure rotation)."""

    threshold_gray: float = 128.0
    min_area_px: float = 4.0
    max_area_px: float = 20000.0
    gate_px: float = 20.0
    centroid_sigma_px: float = 0.3
    max_depth_error: float = 0.25

    def __post_init__(self):
        check_positive(self, "min_area_px", "gate_px", "centroid_sigma_px", "max_depth_error")
        for name, high in (("centroid_sigma_px", 10.0), ("max_depth_error", 10.0)):
            if not math.isfinite(getattr(self, name)) or getattr(self, name) > high:
                raise FieldError(name, f"must be finite and <= {high:g}, got "
                                 f"{getattr(self, name)}")
        if not 0 <= self.threshold_gray < 255:
            raise FieldError("threshold_gray", f"must be in [0, 255), got {self.threshold_gray}")
        if self.max_area_px < self.min_area_px:
            raise FieldError("max_area_px", f"must be >= min_area_px, got {self.max_area_px}")


@dataclass(frozen=True)
class TruthConfig:
    """How the real camera differs from the model the method uses (robustness sweeps).

    The method always uses ``camera`` (intrinsics) and the nominal camera frame C on the
    flange; the ground truth (the true camera, the rendered sensor, the taught image s*)
    uses the true camera: intrinsics fx, fy (and skew) times focal_scale (> 0), principal
    point cx, cy plus principal_point_offset_px (px); pose X_CC' of the true camera frame
    C' in the nominal frame C: translation mount_offset_m (metres, in C) and rotation
    theta*u mount_thetau_rad (radians, |theta| <= pi). A mount error is the paper's
    hand-eye calibration error. The default is no error. Bounds: focal_scale within
    FOCAL_SCALE_RANGE (0.5 to 2), |mount_offset_m| <= 1 m, the principal point offset
    within half the image (checked by :class:`Scenario`).

    label_image: how a rendered run knows which marks are hidden (the ground truth the
    supervisor and the log use, never the method). False (the default): by ray casting each
    mark's centre against the target's plates, as in ideal mode. True: from the label image
    rendered beside the colour one at every frame, pixel-exact (each mark's visible fraction
    of its expected area, logged as ``visible_fraction``; a mark is hidden below half of
    it); it costs a second render pass, a fifth to a third of a rendered frame
    (docs/benchmarks.md).

    renderer: the render engine of a rendered run (the true camera's images):
    "vtk" (the default, headless) or "gl", Drake's RenderEngineGl: faster, but it needs an
    X display (DISPLAY; on a headless machine a virtual one, e.g. Xvfb). Both render the
    same scene with the same lights; their pixels differ slightly (anti-aliasing), so a
    run's features and figures differ a little (the Fig. 7 run: 400 frames against 399),
    not its outcome (tests/end_to_end/test_drake_system.py).
    """

    focal_scale: float = 1.0
    principal_point_offset_px: tuple[float, float] = (0.0, 0.0)
    mount_offset_m: Vec3 = (0.0, 0.0, 0.0)
    mount_thetau_rad: Vec3 = (0.0, 0.0, 0.0)
    label_image: bool = False
    renderer: Renderer = "vtk"

    def __post_init__(self):
        if self.renderer not in RENDERERS:
            raise FieldError("renderer", f"must be one of {', '.join(map(repr, RENDERERS))}, "
                             f"got {short(self.renderer)}")
        if not isinstance(self.label_image, bool):
            raise FieldError("label_image", f"must be a bool, got {short(self.label_image)}")
        low, high = FOCAL_SCALE_RANGE
        if not (isinstance(self.focal_scale, (int, float)) and math.isfinite(self.focal_scale)
                and low <= self.focal_scale <= high):
            raise FieldError("focal_scale", f"must be in [{low:g}, {high:g}], got "
                             f"{short(self.focal_scale)}")
        for name, size in (("principal_point_offset_px", 2), ("mount_offset_m", 3),
                           ("mount_thetau_rad", 3)):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (size,) or not np.all(np.isfinite(value)):
                raise FieldError(name, f"must be {size} finite numbers, got "
                                 f"{short(getattr(self, name))}")
        if math.hypot(*self.mount_offset_m) > 1.0:
            raise FieldError("mount_offset_m", "|mount_offset_m| must be <= 1 m, got "
                             f"{math.hypot(*self.mount_offset_m):.4g} m")
        if np.linalg.norm(self.mount_thetau_rad) > np.pi + 1e-9:
            raise FieldError("mount_thetau_rad", "theta = |mount_thetau_rad| must be <= pi")
