"""Ground truth along a plan: what the true camera would see at each planned pose.

The planner never sees this; it is how a plan is judged (the metrics, the plan-judging
tests): the planned configurations Y placed with the TRUE d*
(:func:`ivs_drake.core.pose.planned_camera_poses`), and at each pose the marks hidden (ray
casting, the true camera's mount included) or outside the image.
"""

from __future__ import annotations

import numpy as np

from ..core.camera import project
from ..core.pose import planned_camera_poses
from ..core.potentials import border_margins
from ..core.raycast import RayCaster
from ..scenario import Scenario
from .true_camera import exact_camera


def hiding_parts_along_plan(scenario: Scenario, Y) -> np.ndarray:
    """Ground truth (N, n) int: the part whose plate hides mark j at the planned pose k
    (its own when seen from behind), -1 when none, the poses placed with the TRUE d* (the
    planner never sees this; it is how a plan is judged): the true camera's
    (:class:`TrueCamera`, its mount X_CC' included) ray casting from each pose's centre,
    which is all of :meth:`TrueCamera.view` that ``hidden`` depends on."""
    camera = exact_camera(scenario)
    poses = planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m()) @ camera.X_CC_true
    caster = RayCaster(camera.p_TM, camera.mark_part, camera.plates)
    return np.array([caster.hidden(p_TC)[1] for p_TC in poses[:, :3, 3]],
                    dtype=np.intp).reshape(len(poses), len(camera.p_TM))


def hidden_along_plan(scenario: Scenario, Y) -> np.ndarray:
    """Ground truth (N, n) bool: mark j hidden at the planned pose k
    (:func:`hiding_parts_along_plan`)."""
    return hiding_parts_along_plan(scenario, Y) >= 0


def outside_along_plan(scenario: Scenario, Y) -> np.ndarray:
    """Ground truth (N, n) bool: mark j's centre outside the image, or behind the camera,
    at the planned pose k, the poses placed with the TRUE d* and projected with the
    scenario's camera (as ``scenario.project_marks``)."""
    poses = planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m())
    K, cam = scenario.camera.intrinsics().K, scenario.camera
    out = np.ones((len(poses), len(scenario.mark_ids())), dtype=bool)
    for k, X_TC in enumerate(poses):
        p_CM = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
        front = p_CM[:, 2] > 0
        if front.any():
            out[k, front] = border_margins(project(p_CM[front], K), cam.width_px,
                                           cam.height_px) < 0
    return out
