"""IdealCamera: the marks as a perfect camera sees them, from the arm's joints.

Replaces rendering plus feature extraction for fast runs of the same diagram, and gives
the ground truth of a rendered run (:class:`ivs_drake.true_camera.TrueCamera`: the
pinhole projection of the true mark centres, the occlusion by ray casting against the
target's plates). The method itself never sees the depths or the occlusion flags; the
classic IBVS baselines get the true depths (their best case). It is the TRUE camera
(scenario.truth: true intrinsics, riding on the nominal camera frame with the mount
error X_CC'); ``X_WC`` is the nominal frame's pose.

Pixel noise (scenario.noise_px > 0) is added to the ``features`` port only (what the
controller sees in ideal mode), never to ``view``: the noise of frame k = round(t / T)
(T the video period) is drawn from ``numpy.random.default_rng([noise_seed, k])``, a pure
function of the time, so repeated evaluations of a frame agree.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ..core.pose import invert_pose
from ..scenario import Scenario
from ..true_camera import TrueCamera
from .kinematics import camera_pose


class IdealCamera(LeafSystem):
    """Input port ``q`` (arm positions). Output ports: ``view`` (abstract
    :class:`ivs_drake.true_camera.View` of the current frame), ``features`` (2n pixels,
    NaN for marks not visible), ``found`` (n: in front, inside the image, not hidden, its
    disk's image area within vision's blob range: View.found),
    ``depth`` (n, metres, Z in C) and ``X_WC`` (16, the camera pose, row-major).

    Args:
        scenario: marks, plates, the true camera, noise_px and noise_seed (features only).
        plant, frame_C: the arm and its camera frame (this system keeps its own plant
            context). X_WT: (4, 4) target pose in W.
    """

    def __init__(self, scenario: Scenario, plant, frame_C, X_WT):
        super().__init__()
        self._plant, self._frame_C = plant, frame_C
        self._plant_context = plant.CreateDefaultContext()
        self._truth = TrueCamera(scenario)
        self._truth.noise_px = 0.0  # the view is exact; features get the noise below
        self._noise_px, self._noise_seed = scenario.noise_px, scenario.noise_seed
        self._period_s = scenario.camera.period_s
        self._X_TW = invert_pose(X_WT)
        n = len(scenario.mark_ids())
        self._q = self.DeclareVectorInputPort("q", plant.num_positions())
        self._pose = self.DeclareVectorOutputPort("X_WC", 16, self._calc_X_WC)
        self._view = self.DeclareAbstractOutputPort(
            "view", lambda: AbstractValue.Make(None), self._calc_view)
        self.DeclareVectorOutputPort("features", 2 * n, self._calc_features)
        self.DeclareVectorOutputPort("found", n, self._calc_found)
        self.DeclareVectorOutputPort("depth", n, self._calc_depth)

    def _calc_X_WC(self, context, output: BasicVector):
        self._plant.SetPositions(self._plant_context, self._q.Eval(context))
        output.SetFromVector(camera_pose(self._plant, self._plant_context, self._frame_C).ravel())

    def _calc_view(self, context, output):
        X_WC = self._pose.Eval(context).reshape(4, 4)
        output.set_value(self._truth.view(self._X_TW @ X_WC))

    def _calc_features(self, context, output: BasicVector):
        view = self._view.Eval(context)
        uv = view.uv
        if self._noise_px > 0:
            frame = round(context.get_time() / self._period_s)
            rng = np.random.default_rng([self._noise_seed, frame])
            uv = uv + rng.normal(scale=self._noise_px, size=uv.shape)
        output.SetFromVector(np.where(view.found[:, None], uv, np.nan).ravel())

    def _calc_found(self, context, output: BasicVector):
        output.SetFromVector(self._view.Eval(context).found.astype(float))

    def _calc_depth(self, context, output: BasicVector):
        output.SetFromVector(self._view.Eval(context).depth)
