"""IdealCamera: the marks as a perfect camera sees them, from the arm's joints.

Replaces rendering plus feature extraction for fast runs of the same diagram, and gives
the ground truth of a rendered run (:class:`ivs_drake.servo.true_camera.TrueCamera`: the
pinhole projection of the true mark centres, the occlusion by ray casting against the
target's plates). The method itself never sees the depths or the occlusion flags; the
classic IBVS baselines get the true depths (their best case). It is the TRUE camera
(scenario.truth: true intrinsics, riding on the nominal camera frame with the mount
error X_CC'); ``X_WC`` is the nominal frame's pose.

Pixel noise (noise_px > 0) is added to the ``features`` port only (what the controller
sees in ideal mode), never to ``view``: the noise of frame k (T the video period,
:func:`ivs_drake.core.frames.frame_index`), :func:`ivs_drake.core.pixel_noise.frame_noise`,
a pure function of the time, so repeated evaluations of a frame agree and the no-Drake
loop draws the same.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from ...core._checks import check_scalar
from ...core.frames import frame_index
from ...core.pixel_noise import with_frame_noise
from ...core.pose import invert_pose
from ...servo.true_camera import TrueCamera


class IdealCamera(LeafSystem):
    """The true camera's exact view of the marks.

    .. pydrake_system::

        name: IdealCamera
        input_ports:
        - q
        output_ports:
        - X_WC
        - view
        - features
        - found
        - depth

    - ``q``: (n_q,) the arm's joint positions, rad.
    - ``X_WC``: abstract RigidTransform, the nominal camera frame C in the world W (m).
    - ``view``: abstract :class:`ivs_drake.servo.true_camera.View`, the frame's ground truth
      (the true camera C' at X_WC X_CC').
    - ``features``: (2n,) pixels [u0, v0, u1, v1, ...] of the true image, with this
      system's pixel noise; NaN for a mark not found.
    - ``found``: (n,) 1.0 where View.found, else 0.0.
    - ``depth``: (n,) Z of each mark in the true camera frame, metres.

    Args:
        truth: the true camera (marks, plates, intrinsics, mount); ``view`` is its exact
            view, the features' noise is this system's.
        plant, frame_C: a finalized plant with the arm and its camera frame C (this
            system keeps its own plant context). X_WT: (4, 4) the target's pose in W.
        period_s: the video period T (s); noise_px (pixels, >= 0) and noise_seed: the
            features' pixel noise (module docstring).
    """

    def __init__(self, truth: TrueCamera, plant, frame_C, X_WT, *, period_s: float,
                 noise_px: float = 0.0, noise_seed: int = 0):
        super().__init__()
        self._plant, self._frame_C = plant, frame_C
        self._plant_context = plant.CreateDefaultContext()
        self._truth = truth
        self._noise_px = check_scalar(noise_px, "noise_px", 0)
        self._noise_seed, self._period_s = noise_seed, period_s
        self._X_TW = invert_pose(np.asarray(X_WT, dtype=float))
        n = len(truth.p_TM)
        self._q = self.DeclareVectorInputPort("q", plant.num_positions())
        self._pose = self.DeclareAbstractOutputPort(
            "X_WC", lambda: AbstractValue.Make(RigidTransform()), self._calc_X_WC)
        self._view = self.DeclareAbstractOutputPort(
            "view", lambda: AbstractValue.Make(None), self._calc_view)
        self.DeclareVectorOutputPort("features", 2 * n, self._calc_features)
        self.DeclareVectorOutputPort("found", n, self._calc_found)
        self.DeclareVectorOutputPort("depth", n, self._calc_depth)

    def _calc_X_WC(self, context, output):
        self._plant.SetPositions(self._plant_context, self._q.Eval(context))
        output.set_value(self._plant.CalcRelativeTransform(
            self._plant_context, self._plant.world_frame(), self._frame_C))

    def _calc_view(self, context, output):
        X_WC = self._pose.Eval(context).GetAsMatrix4()
        output.set_value(self._truth.view_unchecked(self._X_TW @ X_WC))  # a rigid transform

    def _calc_features(self, context, output: BasicVector):
        view = self._view.Eval(context)
        uv = with_frame_noise(view.uv, self._noise_seed,
                              frame_index(context.get_time(), self._period_s), self._noise_px)
        output.SetFromVector(np.where(view.found[:, None], uv, np.nan).ravel())

    def _calc_found(self, context, output: BasicVector):
        output.SetFromVector(self._view.Eval(context).found.astype(float))

    def _calc_depth(self, context, output: BasicVector):
        output.SetFromVector(self._view.Eval(context).depth)
