"""LabelVisibility: how much of each mark the rendered label image shows.

In a rendered run with scenario.truth.label_image the label image says which marks are
hidden: each mark's label pixels are counted against its expected area
(:func:`visible_fractions`), and :func:`ivs_drake.drake.ground_truth.frame_truth` turns the
fractions into the supervisor's inputs. The method never sees them.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageLabel16I

from ..target import MARK_LABEL_BASE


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

    .. pydrake_system::

        name: LabelVisibility
        input_ports:
        - label_image
        - view
        output_ports:
        - visible_fraction

    - ``label_image``: abstract ImageLabel16I (the RgbdSensor's label image, mark k
      labelled MARK_LABEL_BASE + k), W x H pixels.
    - ``view``: abstract :class:`ivs_drake.servo.true_camera.View` of the frame (the
      IdealCamera's): the marks' expected image radii (px) and viewing cosines.
    - ``visible_fraction``: (n,) for each mark, in mark-id order, its label pixels over its
      expected area pi radius_px^2 cos(angle) (dimensionless; 0 when seen edge-on or from
      behind).

    Args:
        num_marks: n.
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
