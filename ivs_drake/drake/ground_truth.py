"""The ground truth of a frame, which the method never sees.

It is the true camera's View (projection, ray casting of the marks' centres). In a
rendered run with scenario.truth.label_image the label image says which marks are hidden:
:class:`LabelVisibility` counts each mark's label pixels against its expected area, and
:func:`frame_truth` turns that into the supervisor's inputs
(:meth:`ivs_drake.servo.supervisor.Supervisor.check`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageLabel16I

from ..core.camera import disk_touches_border
from .target import MARK_LABEL_BASE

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


def visible_fractions(label, view) -> np.ndarray:
    """(n,) pixels of each mark's label over its expected area pi (f r / Z)^2 cos(angle)."""
    n = len(view.depth)
    flat = np.asarray(label).ravel()
    marks = flat[(flat >= MARK_LABEL_BASE) & (flat < MARK_LABEL_BASE + n)]
    counts = np.bincount(marks.astype(np.intp) - MARK_LABEL_BASE, minlength=n)
    expected = np.pi * view.radius_px**2 * np.clip(view.view_cos, 0.0, 1.0)
    return np.where(expected > 0, counts / np.maximum(expected, 1e-9), 0.0)


class LabelVisibility(LeafSystem):
    """How much of each mark the rendered label image shows.

    .. code-block:: text

                      ┌─────────────────┐
        label_image ─>│ LabelVisibility │──> visible_fraction (n: label pixels / area)
               view ─>│                 │
                      └─────────────────┘

    ``label_image``: abstract ImageLabel16I (RgbdSensor's, marks labelled
    MARK_LABEL_BASE + k); ``view``: the IdealCamera's abstract View (the expected areas).
    """

    def __init__(self, num_marks: int):
        super().__init__()
        self._label = self.DeclareAbstractInputPort(
            "label_image", AbstractValue.Make(ImageLabel16I()))
        self._view = self.DeclareAbstractInputPort("view", AbstractValue.Make(None))
        self.DeclareVectorOutputPort("visible_fraction", num_marks, self._calc)

    def _calc(self, context, output: BasicVector):
        label = self._label.Eval(context).data
        output.SetFromVector(visible_fractions(label, self._view.Eval(context)))
