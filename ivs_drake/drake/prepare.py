"""The pre-run sequence: everything a Drake run does before the arm moves (paper sec. 1;
docs/method.md sec. 9), for the run (:func:`ivs_drake.drake.run.run_drake`), the preview
(:func:`ivs_drake.drake.preview.preview_task`) and the campaigns' trials alike.

:func:`prepare_run`, in order, each step a :class:`PreRunCheck`: inverse kinematics of the
initial and desired camera poses (the arm's base placed by the search first when
robot.X_WBase is not given, :func:`.base_placement.with_placed_base`); teaching by showing
(the desired image s*, as the TRUE camera sees it at the desired pose: rendered, or
projected in ideal mode, scenario.run.mode); the first image, taken at the initial pose;
then, for a law that tracks a plan (control.law), the plan from the two images
(reconstruction, planning, timing law; planner.potentials, planner.method) with the arm's
tests (:mod:`.plan_tests`: the joint-path check of phase b and the workcell check as its
acceptance test, the workcell check (reach, limits, elbow, collisions, lines of sight) as
the global stage's reach test), and the camera displacement the arm measures between the
taught and the first joint readings as the reconstruction's prior for a planar target
(:func:`ivs_drake.servo.planning.reconstruct_task`). The diagram is built after this, with
the plan (:func:`ivs_drake.drake.diagram.make_servo_diagram`).

A run stops where a step it cannot go past fails (a pose the arm cannot reach: status
"unreachable"; a mark missing from the taught image: the loop's statuses,
:func:`ivs_drake.servo.supervisor.lost_status`): its :attr:`PreparedRun.setup` is then
None. A planned run whose first image misses a mark gets no plan (task None): its first
frame then says why, with the loop's ground truth. A failed plan is kept in the set-up
(``task.plan.ok`` False) for the run to report. With ``complete=True`` (the preview: the
planned law, rendered) every step runs as far as it can: an unreachable pose's image is
rendered with a free camera (no arm), both images are taken whatever the first one shows,
and the plan is made from them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from ..core.camera import disk_touches_border
from ..core.laws import law_spec
from ..core.pixel_noise import TAUGHT_FRAME, with_frame_noise
from ..memory import release_free_memory
from ..scenario import Scenario
from ..scenario.run_config import apply_run_options, check_run_options
from ..servo.planning import PlannedTask, plan_task
from ..servo.supervisor import lost_status
from ..servo.true_camera import TrueCamera
from .arm import ArmKinematics
from .base_placement import with_placed_base
from .camera import check_renderer
from .plan_tests import arm_plan_tests
from .pose_ik import PoseSolution, solve_pose, solve_task_poses
from .task_setup import (
    RunSetup,
    exact_camera,
    first_image,
    true_camera_image,
    true_scene_camera,
)

POSES = ("initial", "desired")


@dataclass(frozen=True)
class PreRunCheck:
    """One step of :func:`prepare_run`: its name ("initial pose", "desired pose",
    "desired image", "initial image", "plan"), whether it passed, what it found, and the
    run's status when it failed ("unreachable", "fov_exit", "occluded", "feature_lost", a
    plan's status; '' when it passed)."""

    name: str
    ok: bool
    message: str = ""
    status: str = ""


@dataclass
class TakenImage:
    """One image of the set-up: uv (n, 2) the marks found (pixels, NaN where not), found
    (n,) bool, rgba (H, W, 4) the true camera's colour image (None in ideal mode, or when
    a mark behind the camera left nothing to render), depth (n,) the marks' true depths
    in the true camera (metres; <= 0 behind it)."""

    uv: np.ndarray
    found: np.ndarray
    rgba: np.ndarray | None
    depth: np.ndarray


@dataclass
class PreparedRun:
    """The outcome of :func:`prepare_run`.

    scenario: the run's scenario, its base placed; kin: the arm's kinematics on that base.
    poses: {"initial", "desired"}
    :class:`~.pose_ik.PoseSolution`; X_WC: {"initial", "desired"} (4, 4) the camera poses
    in W. images: {"desired", "initial"} :class:`TakenImage` (the ones taken). task: the
    plan (None without one); X_DC_prior: (4, 4) the camera displacement the arm measures
    (None when a pose is unreachable); verdicts: [(len(Y), verdict)] of every path the
    plan's joint-path test judged, in order. checks: the steps' :class:`PreRunCheck`, in
    order. setup: what the diagram is built with, None when the run cannot start.
    """

    scenario: Scenario
    kin: ArmKinematics
    poses: dict
    X_WC: dict
    images: dict = field(default_factory=dict)
    task: PlannedTask | None = None
    X_DC_prior: np.ndarray | None = None
    verdicts: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    setup: RunSetup | None = None

    @property
    def failed(self) -> PreRunCheck | None:
        """The first check that failed (None when every one passed)."""
        return next((check for check in self.checks if not check.ok), None)

    def check(self, name: str) -> PreRunCheck:
        """The check ``name`` (KeyError when that step did not run)."""
        for check in self.checks:
            if check.name == name:
                return check
        raise KeyError(name)

    def q(self, which: str) -> np.ndarray | None:
        """(6,) the joints at the ``which`` pose ("initial", "desired"), None unreached."""
        return self.poses[which].q


def with_run_options(scenario: Scenario, **options) -> Scenario:
    """The scenario a run is made of: its arm's base placed for the scenario as given (the
    search's path planned with its own planner fields; :func:`.base_placement.with_placed_base`),
    then the run's options written into their fields
    (:func:`ivs_drake.scenario.run_config.apply_run_options`). An unknown option is refused
    before the search."""
    check_run_options(**options)
    return apply_run_options(with_placed_base(scenario), **options)


def prepare_run(scenario: Scenario, *, complete: bool = False) -> PreparedRun:
    """The pre-run sequence of ``scenario`` (module docstring), its options already in the
    scenario (:func:`ivs_drake.scenario.run_config.apply_run_options`). ValueError when the
    scenario has no robot section or a rendered run's renderer cannot start (before
    anything is computed)."""
    if scenario.robot is None:
        raise ValueError(f"scenario {scenario.name!r} has no robot section (needed by Drake)")
    rendered = scenario.run.mode == "rendered"
    if rendered:
        check_renderer(scenario.truth.renderer)  # before any set-up: no display, no run
    scenario = with_placed_base(scenario)  # robot.X_WBase None: placed (once, cached)
    kin = ArmKinematics(RigidTransform(scenario.robot.X_WBase.X()))
    X_WT = scenario.robot.X_WT.X()
    X_WC = {"initial": X_WT @ scenario.X_TC_initial(), "desired": X_WT @ scenario.X_TD()}
    poses = dict(zip(POSES, solve_task_poses(kin, scenario.robot, X_WC["initial"],
                                             X_WC["desired"])))
    if complete and not poses["initial"].ok:  # the desired pose's own reach, seeded alone
        poses["desired"] = solve_pose(kin, scenario.robot, X_WC["desired"])
    prepared = PreparedRun(scenario, kin, poses, X_WC)
    for which in POSES:
        prepared.checks.append(_pose_check(which, poses[which]))
    if not complete and prepared.failed:
        return prepared
    scene = true_scene_camera(scenario, X_WT) if rendered else None
    _teach(prepared, scene, rendered)
    if not complete and prepared.failed:
        return prepared
    _take_first_image(prepared, scene, rendered, complete)
    if rendered:  # its renderer, given back before the loop's is made
        del scene
        release_free_memory()  # (a collection costs tens of ms: not where nothing rendered)
    _plan(prepared, tracks_plan=law_spec(scenario.control.law).tracks_plan)
    if all(pose.ok for pose in poses.values()) and prepared.check("desired image").ok:
        prepared.setup = _setup(prepared)  # (a failed plan or first image: the run says so)
    return prepared


def _pose_check(which: str, pose: PoseSolution) -> PreRunCheck:
    if pose.ok:
        return PreRunCheck(f"{which} pose", True, f"the arm reaches it: {pose.error}")
    return PreRunCheck(f"{which} pose", False, f"the arm cannot reach the {which} pose: "
                       f"{pose.reason}", "unreachable")


def _image_check(scenario: Scenario, which: str, found, view, truth) -> PreRunCheck:
    """Every mark found in the image ``which``, else the loop's status of the exact view
    (:func:`ivs_drake.servo.supervisor.lost_status`)."""
    if found.all():
        return PreRunCheck(f"{which} image", True, f"{len(found)}/{len(found)} marks found")
    status, message = lost_status(
        found, view.margin_px < 0, view.hidden, view=view,
        touching=disk_touches_border(view.margin_px, view.radius_px),
        image_size_px=truth.size, part_names=tuple(scenario.occluder_names()))
    return PreRunCheck(f"{which} image", False, f"the {which} image: {message}", status)


def _teach(prepared: PreparedRun, scene, rendered: bool) -> None:
    """The desired image s* (teaching by showing): the true camera's view at the desired
    pose, with the taught image's pixel noise (a stream of its own,
    :data:`ivs_drake.core.pixel_noise.TAUGHT_FRAME`), rendered in rendered mode."""
    scenario = prepared.scenario
    truth = TrueCamera(scenario)
    desired = truth.view(scenario.X_TD())
    s_star = with_frame_noise(desired.uv, scenario.noise_seed, TAUGHT_FRAME, scenario.noise_px)
    found, rgba = desired.found, None
    if rendered and np.all(desired.depth > 0):  # the image rendered at the desired pose
        rgba, s_star, found = true_camera_image(
            scenario, scenario.robot.X_WT.X(), desired.uv, q=prepared.q("desired"),
            X_WC=prepared.X_WC["desired"], noise_frame=TAUGHT_FRAME, scene=scene)
    prepared.images["desired"] = TakenImage(s_star, found, rgba, desired.depth)
    prepared.checks.append(_image_check(scenario, "desired", found, desired, truth))


def _take_first_image(prepared: PreparedRun, scene, rendered: bool, complete: bool) -> None:
    """The video's frame 0 at the initial pose (:func:`.task_setup.first_image`): at the
    arm's camera pose when it reaches it, else (complete) with a free camera there."""
    scenario, q = prepared.scenario, prepared.q("initial")
    X_WT = scenario.robot.X_WT.X()
    X_WC = prepared.kin.camera_pose(q) if q is not None else prepared.X_WC["initial"]
    truth = exact_camera(scenario)
    view = truth.view(np.linalg.inv(X_WT) @ X_WC)
    try:
        rgba, uv, found = first_image(scenario, X_WT, q, X_WC, scene, rendered=rendered)
    except ValueError:  # a mark behind the camera: nothing to match
        if not complete:
            raise
        n = len(scenario.mark_ids())
        rgba, uv, found = None, np.full((n, 2), np.nan), np.zeros(n, bool)
    prepared.images["initial"] = TakenImage(uv, found, rgba, view.depth)
    prepared.checks.append(_image_check(scenario, "initial", found, view, truth))


def _plan(prepared: PreparedRun, *, tracks_plan: bool) -> None:
    """The plan from the two images (module docstring), when the law tracks one and every
    mark is in both; the arm's tests when it reaches the initial pose."""
    images = prepared.images
    if not (tracks_plan and images["desired"].found.all() and images["initial"].found.all()):
        return
    scenario, kin = prepared.scenario, prepared.kin
    q_initial, q_desired = prepared.q("initial"), prepared.q("desired")
    if q_initial is not None and q_desired is not None:
        prepared.X_DC_prior = kin.displacement(q_desired, q_initial)
    tests = None if q_initial is None else arm_plan_tests(
        scenario, kin, q_initial, prepared.X_WC["initial"], prepared.X_DC_prior,
        on_verdict=lambda Y, verdict: prepared.verdicts.append((len(Y), verdict)))
    task = plan_task(scenario, images["desired"].uv, images["initial"].uv,
                     robot_tests=tests, X_DC_prior=prepared.X_DC_prior)
    prepared.task = task
    plan = task.plan
    prepared.checks.append(PreRunCheck("plan", plan.ok, plan.message if plan.ok else
                                       f"plan failed: {plan.message}",
                                       "" if plan.ok else plan.status))


def _setup(prepared: PreparedRun) -> RunSetup:
    desired, initial = prepared.images["desired"], prepared.images["initial"]
    return RunSetup(prepared.q("initial"), prepared.q("desired"), prepared.X_WC["initial"],
                    prepared.X_WC["desired"], desired.uv, desired.depth, initial.uv,
                    initial.found, task=prepared.task,
                    images={} if desired.rgba is None else {"desired": desired.rgba})
