"""Everything a Drake run does before the arm moves (paper sec. 1; docs/method.md sec. 9).

:func:`set_up_run`, in order: inverse kinematics of the initial and desired camera poses;
teaching by showing (the desired image s*, as the TRUE camera sees it at the desired pose:
rendered, or projected in ideal mode); the first image, taken at the initial pose; then,
for the planned law, the plan from the two images (reconstruction, planning, timing law)
with the arm's tests (:mod:`.plan_tests`: the joint-path check of phase b and the workcell
check as its acceptance test, the workcell check (reach, limits, elbow, collisions, lines
of sight) as the global stage's reach test), and the camera displacement the arm measures
between the taught and the first joint readings as the reconstruction's prior
for a planar target (:func:`ivs_drake.servo.planning.reconstruct_task`). The diagram is built after
this, with the plan (:func:`ivs_drake.drake.diagram.make_servo_diagram`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from ..core.features import extract_blobs, match_marks
from ..core.laws import law_spec
from ..core.pose import invert_pose
from ..scenario import Scenario
from ..servo.planning import PlannedTask, plan_task
from ..servo.supervisor import lost_status
from ..servo.true_camera import BORDER_TOUCH_PX, exact_camera
from .arm import ArmKinematics
from .camera import SceneCamera, render_scene
from .plan_tests import arm_plan_tests
from .pose_ik import solve_task_poses

#: The pixel noise of the taught image s* is drawn from default_rng([noise_seed, this]):
#: a stream no video frame k (default_rng([noise_seed, k])) uses. (Beware:
#: default_rng(seed) draws what default_rng([seed, 0]) does, frame 0's noise.)
TAUGHT_NOISE_STREAM = 2**62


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


def set_up_run(scenario: Scenario, kin: ArmKinematics, *, mode: str, controller: str,
               potentials: str | None, planner: str | None) -> RunSetup | tuple[str, str]:
    """The run's set-up (module docstring), or (status, message) when the run ends before
    the arm moves: a pose the arm cannot reach ("unreachable"), a mark missing from the
    taught image (the loop's statuses, :func:`ivs_drake.servo.supervisor.lost_status`). A
    planned run whose first image misses a mark gets no plan (task None): its first frame
    then says why, with the loop's ground truth. A failed plan is returned in the set-up
    (``task.plan.ok`` False) for the caller to report."""
    robot, X_WT = scenario.robot, scenario.robot.X_WT.X()
    X_WC_initial, X_WC_desired = X_WT @ scenario.X_TC_initial(), X_WT @ scenario.X_TD()
    initial, desired = solve_task_poses(kin, robot, X_WC_initial, X_WC_desired)
    for which, pose in (("initial", initial), ("desired", desired)):
        if not pose.ok:
            return "unreachable", f"the arm cannot reach the {which} pose: {pose.reason}"
    q_initial, q_desired = initial.q, desired.q

    # The true camera: s* is what it sees at the desired pose, with the camera's pixel noise
    # drawn from a stream of its own (default_rng(seed) is default_rng([seed, 0]), frame 0's).
    taught_noise = np.random.default_rng([scenario.noise_seed, TAUGHT_NOISE_STREAM])
    truth = exact_camera(scenario).with_noise(scenario.noise_px, taught_noise)
    desired = truth.view(scenario.X_TD())
    s_star, found, images = desired.uv, desired.found, {}
    scene = true_scene_camera(scenario, X_WT) if mode == "rendered" else None
    if mode == "rendered" and np.all(desired.depth > 0):  # teaching by showing: the image
        images["desired"], s_star, found = true_camera_image(  # rendered at the desired pose
            scenario, X_WT, desired.uv, q=q_desired, noise_rng=taught_noise, scene=scene)
    if not found.all():  # the loop's definitions (supervisor.lost_status)
        status, message = lost_status(
            found, desired.margin_px < 0, desired.hidden, view=desired,
            touching=desired.margin_px < desired.radius_px + BORDER_TOUCH_PX,
            image_size_px=truth.size, part_names=tuple(scenario.occluder_names()))
        return status, f"the desired image: {message}"

    s_initial, found_initial = first_image(scenario, X_WT, q_initial,
                                           kin.camera_pose(q_initial), scene)
    setup = RunSetup(q_initial, q_desired, X_WC_initial, X_WC_desired, s_star, desired.depth,
                     s_initial, found_initial, images=images)
    del scene  # its renderer, before the loop's
    if law_spec(controller).tracks_plan and found_initial.all():
        X_DC = kin.displacement(q_desired, q_initial)
        setup.task = plan_task(
            scenario, s_star, s_initial, potentials, method=planner,
            robot_tests=arm_plan_tests(scenario, kin, q_initial, X_WC_initial, X_DC),
            X_DC_prior=X_DC)
    return setup


def first_image(scenario: Scenario, X_WT, q_initial, X_WC_initial,
                scene: SceneCamera | None):
    """(s (n, 2), found (n,)): the features of the video's frame 0, the arm at the joints
    q_initial (6,) that put the camera at X_WC_initial (4, 4, in W): the blobs of the image
    rendered in ``scene`` matched to the true projections (rendered mode), or, with no
    scene, the projections (ideal mode); with
    frame 0's pixel noise, default_rng([noise_seed, 0]), as the diagram's
    FeatureExtractor and IdealCamera draw it."""
    noise = np.random.default_rng([scenario.noise_seed, 0])
    view = exact_camera(scenario).view(invert_pose(X_WT) @ X_WC_initial)
    if scene is not None:
        _, uv, found = true_camera_image(scenario, X_WT, np.nan_to_num(view.uv, nan=-1e6),
                                         q=q_initial, noise_rng=noise, scene=scene)
        return uv, found
    uv = view.uv
    if scenario.noise_px > 0:
        uv = uv + noise.normal(scale=scenario.noise_px, size=uv.shape)
    return np.where(view.found[:, None], uv, np.nan), view.found


def true_scene_camera(scenario: Scenario, X_WT) -> SceneCamera:
    """The TRUE camera (scenario.truth: intrinsics, mount X_CC') on the arm, with the
    target at X_WT (4, 4): the scene the set-up renders its images in."""
    return SceneCamera(scenario, X_WT, X_WBase=RigidTransform(scenario.robot.X_WBase.X()),
                       intrinsics=scenario.true_intrinsics(), X_PC=scenario.X_CC_true(),
                       engine=scenario.truth.renderer)


def true_camera_image(scenario, X_WT, expected_uv, *, q=None, X_WC=None, noise_rng=None,
                      scene: SceneCamera | None = None):
    """(rgba (H, W, 4), uv (n, 2), found (n,)): the colour image the TRUE camera
    (scenario.truth: intrinsics, mount X_CC') renders with the arm at the joints q (in
    ``scene``, :func:`true_scene_camera`, made here if None), or, with no arm, with the
    nominal camera frame at X_WC (4, 4); and the marks found in it, matched to expected_uv
    (n, 2) as the run's feature extractor matches its first frame (blobs touching the
    border dropped). With ``noise_rng`` (a numpy Generator) and scenario.noise_px > 0 the
    centroids get the camera's pixel noise (as the run's FeatureExtractor's: sigma noise_px
    per coordinate, in the blobs' order, before matching). Raises ValueError for a mark
    behind the camera."""
    if q is not None:
        scene = true_scene_camera(scenario, X_WT) if scene is None else scene
        rgba, _ = scene.render(q)
    else:
        rgba, _ = render_scene(scenario, X_WT, X_WC=np.asarray(X_WC) @ scenario.X_CC_true(),
                               intrinsics=scenario.true_intrinsics(),
                               engine=scenario.truth.renderer)
    v = scenario.vision
    blobs = extract_blobs(rgba, threshold=v.threshold_gray, min_area_px=v.min_area_px,
                          max_area_px=v.max_area_px)
    uv = blobs.uv[~blobs.touches_border]
    if noise_rng is not None and scenario.noise_px > 0 and len(uv):
        uv = uv + noise_rng.normal(scale=scenario.noise_px, size=uv.shape)
    uv, found = match_marks(uv, expected_uv, gate_px=v.gate_px)
    return rgba, uv, found
