"""The checks of a :class:`~.scenario.Scenario` that involve several of its sections.

Each section checks its own values on construction; what only the whole scenario can judge
(a gain against the camera's period, a margin against the image size, the poses against the
target and the image, an obstacle's colour against the vision threshold, d* estimated
against the true one) is checked here, in the order :meth:`Scenario.__post_init__` calls
these functions. Each raises a FieldError naming the dotted field path.
"""

from __future__ import annotations

import numpy as np

from ..core.camera import border_margin, project
from .control_config import MAX_CONVERGED_FRACTION, MAX_GAIN_PERIODS
from .typed_yaml import FieldError, short
from .workcell_config import RENDER_GAIN

D_STAR_FACTOR = 10.0  # d_star_estimate_m within this factor of the true d*


def check_control(scenario) -> None:
    """control.lambda_per_s below MAX_GAIN_PERIODS / camera.period_s; control.
    converged_error_px at most MAX_CONVERGED_FRACTION of the smaller image side."""
    camera, control = scenario.camera, scenario.control
    period_s = camera.period_s
    if not control.lambda_per_s * period_s < MAX_GAIN_PERIODS:
        raise FieldError(("control", "lambda_per_s"), f"must be < {MAX_GAIN_PERIODS:g} / "
                         f"camera.period_s = {MAX_GAIN_PERIODS / period_s:g} 1/s (the "
                         "command is held a frame: beyond it the error grows by "
                         f"|1 - lambda period_s| > 1 a frame), got "
                         f"{control.lambda_per_s}")
    side = min(camera.width_px, camera.height_px)
    if control.converged_error_px > MAX_CONVERGED_FRACTION * side:
        raise FieldError(("control", "converged_error_px"), "must be <= "
                         f"{MAX_CONVERGED_FRACTION * side:g} px ({MAX_CONVERGED_FRACTION:.0%} "
                         f"of the image's {side} px), got {control.converged_error_px}")


def check_image_margins(scenario) -> None:
    """truth.principal_point_offset_px within half the image; planner.alpha_px and
    planner.constraints.border_margin_px below half the smaller image side, alpha_px above
    border_margin_px."""
    cam, planner = scenario.camera, scenario.planner
    for k, (offset, size) in enumerate(zip(scenario.truth.principal_point_offset_px,
                                           (cam.width_px, cam.height_px), strict=True)):
        if abs(offset) > size / 2:
            raise FieldError(("truth", "principal_point_offset_px", k),
                             f"must be within half the image ({size / 2:g} px), got {offset}")
    half = min(cam.width_px, cam.height_px) / 2
    for where, margin_px in ((("planner", "alpha_px"), planner.alpha_px),
                             (("planner", "constraints", "border_margin_px"),
                              planner.constraints.border_margin_px)):
        if margin_px >= half:
            raise FieldError(where, f"must be < half the image ({half:g} px: the "
                             f"{cam.width_px} x {cam.height_px} px image has no point "
                             f"farther from its border), got {margin_px:g}")
    margin = planner.constraints.border_margin_px
    if not planner.alpha_px > margin:
        raise FieldError(("planner", "alpha_px"), "must be > constraints.border_margin_px "
                         f"(the visibility potential's wall stands there: {margin:g} px), "
                         f"got {planner.alpha_px:g}")


def check_guarded_pairs(scenario) -> None:
    """Explicit guarded pairs: known mark ids and parts, the mark not on the part, each
    pair once."""
    ids, parts = scenario.mark_ids(), scenario.part_names()
    pairs = scenario.planner.guarded_pairs
    explicit = () if pairs == "auto" else pairs
    for k, (mark_id, part) in enumerate(explicit):
        where = ("planner", "guarded_pairs", k)
        if mark_id not in ids:
            raise FieldError(where, f"unknown mark id {mark_id}")
        if part not in parts:
            raise FieldError(where, f"unknown part {short(part)}")
        if scenario.mark_part_index()[ids.index(mark_id)] == parts.index(part):
            raise FieldError(where, f"mark {mark_id} belongs to part {part!r}")
        if (mark_id, part) in explicit[:k]:
            raise FieldError(where, f"repeats the pair (mark {mark_id}, part {part!r}) of "
                             f"guarded_pairs[{explicit.index((mark_id, part))}]")


def check_poses(scenario) -> None:
    """At poses.X_TD and poses.X_TC_initial, with the model camera: every mark in front of
    the camera and inside the image, every part's plate seen from its front."""
    ids, cam = scenario.mark_ids(), scenario.camera
    for field, X_TC in (("X_TD", scenario.X_TD()), ("X_TC_initial", scenario.X_TC_initial())):
        p_CM = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
        behind = [ids[j] for j in np.flatnonzero(p_CM[:, 2] <= 0)]
        if behind:
            raise FieldError(("poses", field), f"marks {behind} are behind the camera")
        margin = border_margin(project(p_CM, cam.intrinsics().K), cam.width_px, cam.height_px)
        if np.any(margin < 0):
            outside = [ids[j] for j in np.flatnonzero(margin < 0)]
            raise FieldError(("poses", field), f"marks {outside} project outside the image")
        for part in scenario.target.parts:
            if part.normal() @ (X_TC[:3, 3] - part.plate_vertices().mean(axis=0)) <= 0:
                raise FieldError(("poses", field), f"the camera sees the back of {part.name}")


def check_obstacle_colours(scenario) -> None:
    """workcell.obstacles[k].rgba darker, once lit (RENDER_GAIN), than vision.threshold_gray:
    else its image would be taken for marks."""
    threshold = scenario.vision.threshold_gray
    for k, obstacle in enumerate(scenario.workcell.obstacles):
        if RENDER_GAIN * 255 * max(obstacle.rgba[:3]) >= threshold:
            raise FieldError(("workcell", "obstacles", k, "rgba"), "is as bright as a mark "
                             f"once lit (a channel times {RENDER_GAIN:g} at or above "
                             f"vision.threshold_gray = {threshold:g} of "
                             "255): its image would be taken for marks")


def check_d_star_estimate(scenario) -> None:
    """d_star_estimate_m within a factor D_STAR_FACTOR of the true d* (from the geometry)."""
    d_star = scenario.d_star_m()
    if not d_star / D_STAR_FACTOR <= scenario.d_star_estimate_m <= d_star * D_STAR_FACTOR:
        raise FieldError("d_star_estimate_m", f"must be within a factor {D_STAR_FACTOR:g} of "
                         f"the true d* ({d_star:.4g} m), got {scenario.d_star_estimate_m}")
