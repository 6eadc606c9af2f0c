"""The ground truth of a frame, which the method never sees.

It is the true camera's View (projection, ray casting of the marks' centres). In a
rendered run with scenario.truth.label_image the label image says which marks are hidden:
:class:`ivs_drake.drake.systems.label_visibility.LabelVisibility` counts each mark's label
pixels against its expected area, and :func:`frame_truth` turns that into the supervisor's
inputs (:meth:`ivs_drake.servo.supervisor.Supervisor.check`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.camera import disk_touches_border

#: A mark whose label covers less than this fraction of its expected area is hidden (the
#: run stops), less than PARTLY_HIDDEN explains a lost mark as occluded.
MOSTLY_HIDDEN, PARTLY_HIDDEN = 0.5, 0.9


class FrameTruth(NamedTuple):
    """(n,) bool each: the mark's centre outside the image (or behind the camera), hidden,
    partly hidden, its disk touching the border (core.camera.disk_touches_border)."""

    outside: np.ndarray
    hidden: np.ndarray
    partly: np.ndarray
    touching: np.ndarray


def frame_truth(view, visible_fraction=None) -> FrameTruth:
    """The supervisor's ground truth of a frame from the true camera's View and, in
    rendered mode, the label image's visible fractions (n,): a mark is then hidden below
    MOSTLY_HIDDEN of its area (unless cut by the border), partly below PARTLY_HIDDEN."""
    outside = view.margin_px < 0
    touching = disk_touches_border(view.margin_px, view.radius_px)
    if visible_fraction is None:
        return FrameTruth(outside, view.hidden, view.hidden, touching)
    visible = np.asarray(visible_fraction)
    hidden = (visible < MOSTLY_HIDDEN) & ~touching  # cut by the border, not by the target
    return FrameTruth(outside, hidden, visible < PARTLY_HIDDEN, touching)
