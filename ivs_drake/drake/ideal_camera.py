"""IdealCamera: the marks as a perfect camera sees them, from the arm's joints.

Replaces rendering plus feature extraction for fast runs of the same diagram, and gives
the ground truth of a rendered run: the pinhole projection of the true mark centres and
the occlusion by ray casting against the target's plates
(:func:`ivs_drake.core.raycast.hidden_marks`). The method itself never sees the depths or
the occlusion flags; the classic IBVS baselines get the true depths (their best case).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ..core.camera import border_margin, project
from ..core.pose import invert_pose, transform_points
from ..core.raycast import Plate, hidden_marks
from ..scenario import Scenario
from .kinematics import camera_pose


class IdealCamera(LeafSystem):
    """Input port ``q`` (arm positions). Output ports: ``features`` (2n pixels, NaN for
    marks not visible), ``found`` (n: inside the image and not hidden), ``depth`` (n,
    metres, Z in C), ``hidden`` (n, ray-casting ground truth), ``true_uv`` (2n, the
    projection whether visible or not) and ``X_WC`` (16, the camera pose, row-major).

    Args:
        scenario: marks, plates and camera. plant, frame_C: the arm and its camera frame
            (this system keeps its own plant context). X_WT: (4, 4) target pose in W.
    """

    def __init__(self, scenario: Scenario, plant, frame_C, X_WT):
        super().__init__()
        self._plant, self._frame_C = plant, frame_C
        self._plant_context = plant.CreateDefaultContext()
        self._K = scenario.camera.intrinsics().K
        self._size = (scenario.camera.width_px, scenario.camera.height_px)
        self._p_WM = transform_points(X_WT, scenario.p_TM())
        self._mark_plate = scenario.mark_part_index()
        self._plates = [Plate(name, transform_points(X_WT, vertices), X_WT[:3, :3] @ normal)
                        for name, (vertices, normal) in zip(scenario.part_names(),
                                                            scenario.plates())]
        n = self._p_WM.shape[0]
        self._q = self.DeclareVectorInputPort("q", plant.num_positions())
        self._view = self.DeclareAbstractOutputPort(
            "view", lambda: AbstractValue.Make({}), self._calc_view)
        for name, size in (("features", 2 * n), ("found", n), ("depth", n), ("hidden", n),
                           ("true_uv", 2 * n), ("X_WC", 16)):
            self.DeclareVectorOutputPort(name, size, self._copier(name))

    def _calc_view(self, context, output):
        self._plant.SetPositions(self._plant_context, self._q.Eval(context))
        X_WC = camera_pose(self._plant, self._plant_context, self._frame_C)
        p_CM = transform_points(invert_pose(X_WC), self._p_WM)
        hidden, _ = hidden_marks(X_WC[:3, 3], self._p_WM, self._mark_plate, self._plates)
        depth = p_CM[:, 2]
        in_front = depth > 0
        uv = np.full((len(depth), 2), np.nan)
        uv[in_front] = project(p_CM[in_front], self._K)
        margin = np.where(in_front, border_margin(np.nan_to_num(uv), *self._size), -np.inf)
        found = in_front & (margin >= 0) & ~hidden
        output.set_value({"features": np.where(found[:, None], uv, np.nan).ravel(),
                          "found": found.astype(float), "depth": depth,
                          "hidden": hidden.astype(float), "true_uv": uv.ravel(),
                          "X_WC": X_WC.ravel()})

    def _copier(self, name):
        def calc(context, output: BasicVector):
            output.SetFromVector(self.GetOutputPort("view").Eval(context)[name])
        return calc
