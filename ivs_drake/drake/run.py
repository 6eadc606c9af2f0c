"""Run the servoing diagram to a status (issue: the Drake diagram).

Sequence (paper sec. 1): inverse kinematics of the initial and desired camera poses;
teaching by showing (the desired image rendered at the desired pose); the diagram starts
at the initial pose, the TrajectorySource plans from the first image; the planned camera
path is mapped to joints and checked (phase b) before anything moves; then the loop runs
at the video rate until the Supervisor gives a status. Ground truth for the status and the
log: the IdealCamera (projection, ray casting) and, in rendered mode, the label image.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from ..choices import CONTROLLERS, MODES, PLANNERS, POTENTIALS
from ..core.features import extract_blobs, match_marks
from ..core.pose import invert_pose
from ..ideal_loop import planned_camera_poses
from ..results import RunRecorder, RunResult
from ..scenario import Scenario
from ..supervisor import Supervisor, lost_status
from ..true_camera import BORDER_TOUCH_PX, TrueCamera
from .arm import add_arm, camera_frame
from .camera import render_images, render_scene
from .diagram import make_servo_diagram
from .kinematics import joint_path, solve_ik
from .target import MARK_LABEL_BASE
from .visualization import (
    FOLLOWED_RGBA,
    PLANNED_RGBA,
    animate_camera,
    draw_camera_poses,
    frustum_camera,
    scene_points,
)

#: A mark whose label covers less than this fraction of its expected area is hidden (the
#: run stops), less than PARTLY_HIDDEN explains a lost mark as occluded.
MOSTLY_HIDDEN, PARTLY_HIDDEN = 0.5, 0.9
#: The pixel noise of the taught image s* is drawn from default_rng([noise_seed, this]):
#: a stream no video frame k (default_rng([noise_seed, k])) uses. (Beware:
#: default_rng(seed) draws what default_rng([seed, 0]) does, frame 0's noise.)
TAUGHT_NOISE_STREAM = 2**62


class _Kinematics:
    """The arm alone, for inverse kinematics in the world frame."""

    def __init__(self, scenario: Scenario):
        self.robot = scenario.robot
        self.plant = MultibodyPlant(time_step=0.0)
        arm = add_arm(self.plant, RigidTransform(self.robot.X_WBase.X()))
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.frame_C = camera_frame(self.plant, arm)

    def ik(self, X_WC, q_seed):
        r = self.robot
        return solve_ik(self.plant, self.context, self.frame_C, X_WC, q_seed,
                        tol_m=r.ik_tol_m, tol_rad=r.ik_tol_rad, max_iters=r.ik_max_iters)

    def path(self, X_WC_path, q_start):
        r = self.robot
        return joint_path(self.plant, self.context, self.frame_C, X_WC_path, q_start,
                          tol_m=r.ik_tol_m, tol_rad=r.ik_tol_rad, max_iters=r.ik_max_iters,
                          limit_margin_rad=r.joint_limit_margin_rad,
                          max_joint_step_rad=r.max_joint_step_rad,
                          follow_tol_m=r.follow_tol_m, follow_tol_rad=r.follow_tol_rad)


def run_drake(scenario: Scenario, *, mode: str = "rendered", controller: str | None = None,
              potentials: str | None = None, planner: str | None = None,
              meshcat: Meshcat | None = None, progress=None, on_frame=None) -> RunResult:
    """Simulate the task in the Drake diagram and return its status and log.

    Args:
        mode: "rendered" (RgbdSensor + OpenCV) or "ideal" (IdealCamera). A rendered run
            keeps its desired (taught), first and last colour images in ``images``, and
            calls on_frame(t_s, rgba, s, s_ref, s_goal) (if given) with every logged frame:
            the colour image, the features found, the reference s*(t) and the taught s*
            (each (n, 2)), e.g. :meth:`ivs_drake.report.video.CameraVideo.add`. Nothing
            else is kept.
        controller: "planned", "ibvs-current" | "ibvs-desired" | "ibvs-mean" or "pbvs"
            (None: scenario.control.law). A pbvs frame whose reconstruction fails ends
            the run with the status "reconstruction_failed". potentials: "both" | "visibility" | "none".
        planner: "auto" | "potential-field" | "global" (None: scenario.planner.method); the
            joint-path check is the plan's ``accept`` test, so a path the arm cannot follow
            sends "auto" to the global stage and the global stage to a new search.
        meshcat: if given, the run is recorded there (robot, target, the planned and the
            executed camera paths); see :func:`ivs_drake.drake.visualization.save_recording`.
        progress: optional callable(t_s, expected_end_s, horizon_s) called after every
            frame: the end expected when the run converges on time (the end of the path
            plus the convergence hold; None without a planned path) and the horizon, the
            end of the path plus the timeout (an upper bound of the run's length).
    """
    controller = scenario.control.law if controller is None else controller
    for name, value, allowed in (("mode", mode, MODES), ("controller", controller, CONTROLLERS),
                                 ("potentials", potentials, (None, *POTENTIALS)),
                                 ("planner", planner, (None, *PLANNERS))):
        if value not in allowed:
            raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    if scenario.robot is None:
        raise ValueError(f"scenario {scenario.name!r} has no robot section (needed by Drake)")
    recorder = RunRecorder(controller)
    finish = recorder.finish
    kin = _Kinematics(scenario)
    recorder.joint_limits_rad = (kin.plant.GetPositionLowerLimits(),
                                 kin.plant.GetPositionUpperLimits())
    X_WT = scenario.robot.X_WT.X()
    q_initial, ok, error = kin.ik(X_WT @ scenario.X_TC_initial(), scenario.robot.q_seed_rad)
    if not ok:
        return finish("unreachable", f"the arm cannot reach the initial pose ({error})")
    q_desired, ok, error = kin.ik(X_WT @ scenario.X_TD(), q_initial)
    if not ok:
        return finish("unreachable", f"the arm cannot reach the desired pose ({error})")

    # The true camera: s* is what it sees at the desired pose, with the camera's pixel noise
    # drawn from a stream of its own (default_rng(seed) is default_rng([seed, 0]), frame 0's).
    taught_noise = np.random.default_rng([scenario.noise_seed, TAUGHT_NOISE_STREAM])
    truth = TrueCamera(scenario, taught_noise)
    desired = truth.view(scenario.X_TD())
    s_star, found = desired.uv, desired.found
    if mode == "rendered" and np.all(desired.depth > 0):  # teaching by showing: the image
        taught, s_star, found = true_camera_image(  # rendered at the desired pose
            scenario, X_WT, desired.uv, q=q_desired, noise_rng=taught_noise)
        recorder.images = {"desired": taught}
    if not found.all():  # the loop's definitions (supervisor.lost_status)
        status, message = lost_status(
            found, desired.margin_px < 0, desired.hidden, view=desired,
            touching=desired.margin_px < desired.radius_px + BORDER_TOUCH_PX,
            image_size_px=truth.size, part_names=tuple(scenario.part_names()))
        return finish(status, f"the desired image: {message}")
    recorder.s_goal = s_star
    X_WC_initial = X_WT @ scenario.X_TC_initial()
    system = make_servo_diagram(
        scenario, mode=mode, controller=controller, s_star=s_star, Z_star=desired.depth,
        initial_uv=truth.view(scenario.X_TC_initial()).uv, potentials=potentials,
        planner=planner, meshcat=meshcat,
        accept=lambda Y: _joint_path_problem(scenario, kin, Y, X_WC_initial, q_initial))
    simulator = Simulator(system.diagram)
    # The only continuous state integrates the held joint velocities (piecewise constant):
    # one explicit Euler step per video period is exact.
    ResetIntegratorFromFlags(simulator, "explicit_euler", scenario.camera.period_s)
    context = simulator.get_mutable_context()
    system.set_initial_positions(context, q_initial)
    simulator.Initialize()  # the TrajectorySource plans from the first image here
    if meshcat is not None:  # the replay: both camera poses drawn, the view framed on them
        draw_camera_poses(meshcat, **frustum_camera(scenario), X_WC_initial=X_WC_initial,
                          X_WC_desired=X_WT @ scenario.X_TD(),
                          points_W=scene_points(scenario, X_WT, X_WC_initial[:3, 3]))
    source_context = system.source.GetMyContextFromRoot(context)
    task = system.source.task(source_context)
    duration_s = 0.0
    # No task for "planned": a mark was missing from the first image; the loop's first
    # frame then says why, with the loop's definitions (supervisor.lost_status).
    if controller == "planned" and task is not None:
        if meshcat is not None and len(task.plan.Y):
            X_WC = _planned_world_poses(task.plan.Y, X_WC_initial, scenario.d_star_estimate_m)
            meshcat.SetLine("paths/planned", X_WC[:, :3, 3].T.copy(), 3.0, PLANNED_RGBA)
        if not task.plan.ok:
            return finish(task.plan.status, f"plan failed: {task.plan.message}", task)
        duration_s = task.trajectory.duration_s
    recorder.loop_starts()
    return _loop(scenario, system, simulator, recorder, task, s_star, duration_s, meshcat,
                 progress, on_frame)


def _taught_image(scenario, X_WT, q_desired, expected_uv):
    """s* (n, 2) and found (n,) from the colour image the TRUE camera (scenario.truth:
    intrinsics, mount X_CC') renders with the arm at the desired joints."""
    return true_camera_image(scenario, X_WT, expected_uv, q=q_desired)[1:]


def true_camera_image(scenario, X_WT, expected_uv, *, q=None, X_WC=None, noise_rng=None):
    """(rgba (H, W, 4), uv (n, 2), found (n,)): the colour image the TRUE camera
    (scenario.truth: intrinsics, mount X_CC') renders with the arm at the joints q, or, with
    no arm, with the nominal camera frame at X_WC (4, 4); and the marks found in it, matched
    to expected_uv (n, 2) as the run's feature extractor matches its first frame (blobs
    touching the border dropped). With ``noise_rng`` (a numpy Generator) and
    scenario.noise_px > 0 the centroids get the camera's pixel noise (as the run's
    FeatureExtractor's: sigma noise_px per coordinate, in the blobs' order, before matching;
    run_drake's taught s* draws it from [noise_seed, TAUGHT_NOISE_STREAM]). Raises
    ValueError for a mark behind the camera."""
    if q is not None:
        rgba, _ = render_scene(scenario, X_WT, q=q,
                               X_WBase=RigidTransform(scenario.robot.X_WBase.X()),
                               intrinsics=scenario.true_intrinsics(), X_PC=scenario.X_CC_true())
    else:
        rgba, _ = render_scene(scenario, X_WT, X_WC=np.asarray(X_WC) @ scenario.X_CC_true(),
                               intrinsics=scenario.true_intrinsics())
    v = scenario.vision
    blobs = extract_blobs(rgba, threshold=v.threshold_gray, min_area_px=v.min_area_px,
                          max_area_px=v.max_area_px)
    uv = blobs.uv[~blobs.touches_border]
    if noise_rng is not None and scenario.noise_px > 0 and len(uv):
        uv = uv + noise_rng.normal(scale=scenario.noise_px, size=uv.shape)
    uv, found = match_marks(uv, expected_uv, gate_px=v.gate_px)
    return rgba, uv, found


def _planned_world_poses(Y, X_WC_initial, d_star_m: float) -> np.ndarray:
    """X_WC_k (N, 4, 4) of the planned configurations Y (N, 6) placed with the distance
    d_star_m: X_WD = X_WC_i X_DC_i^-1 with p_DC_i = d* t_i (phase b, docs/method.md sec. 9)."""
    X_DC = planned_camera_poses(np.eye(4), Y, d_star_m)
    X_WD = X_WC_initial @ invert_pose(X_DC[0])
    return np.einsum("ij,kjl->kil", X_WD, X_DC)


def d_star_scales(low: float, high: float) -> list[float]:
    """The d* factors the joint-path check tries: 1 first, then low, high and their
    geometric means with 1 (a geometric grid over [low, high])."""
    return list(dict.fromkeys([1.0, low, high, float(np.sqrt(low)), float(np.sqrt(high))]))


def _joint_path_problem(scenario, kin, Y, X_WC_initial, q_initial):
    """Phase b under an uncertain d*: the planned path Y (N, 6) placed at every d* scale of
    robot.d_star_uncertainty (:func:`d_star_scales`) and mapped to joints. The image-based
    tracking follows the path at the TRUE scale, which the method does not know.

    Returns None when the arm can follow it at every scale; ("ok", warning) when it can at
    the estimate but not at every scale; ("weak", warning) when it can at some scales but
    not at the estimate (the planner then looks for a better path first); (status, why) of
    the estimate's own check when it can at none.
    """
    d_est = scenario.d_star_estimate_m
    results = {}
    for factor in d_star_scales(*scenario.robot.d_star_uncertainty):
        _, status, message = kin.path(_planned_world_poses(Y, X_WC_initial, factor * d_est),
                                      q_initial)
        results[factor] = (status, message)
    failing = [f for f, (status, _) in results.items() if status != "ok"]
    if not failing:
        return None
    status, message = results[1.0]
    if len(failing) == len(results):
        low, high = scenario.robot.d_star_uncertainty
        scales = f"any d* from x{low:g} to x{high:g} the estimate" if len(results) > 1 \
            else "the d* estimate"
        why = f"the arm cannot follow the plan at {scales} (at the estimate: {message})"
        return status, why
    scales = ", ".join(f"x{f:.3g}" for f in sorted(failing))
    why = (f"the arm could not follow the plan were d* {scales} the estimate "
           f"({results[failing[0]][1]})")
    return ("ok" if status == "ok" else "weak"), why


def _loop(scenario, system, simulator, recorder, task, s_star, duration_s, meshcat, progress,
          on_frame=None):
    """The video-rate loop: advance one period, record, ask the supervisor."""
    log = recorder.log
    ctrl, T = scenario.control, scenario.camera.period_s
    context = simulator.get_context()
    sub = {name: getattr(system, name).GetMyContextFromRoot(context) for name in (
        "ideal_camera", "source", "controller")}
    features = system.features_system()
    features_context = features.GetMyContextFromRoot(context)
    X_TW = invert_pose(system.station.X_WT)
    ideal = system.ideal_camera
    distance0 = np.linalg.norm((X_TW @ _X_WC(ideal, sub))[:3, 3])
    view_port = ideal.GetOutputPort("view")
    supervisor = Supervisor(s_star, duration_s, ctrl.converged_error_px, ctrl.converged_hold_s,
                            ctrl.timeout_s, ctrl.divergence_factor * distance0, T,
                            (scenario.camera.width_px, scenario.camera.height_px),
                            tuple(scenario.part_names()))
    if meshcat is not None and system.visualizer is not None:
        system.visualizer.StartRecording()
    status, camera_poses = None, []
    for frame in range(int(np.ceil((duration_s + ctrl.timeout_s) / T)) + 2):
        t = frame * T
        try:
            simulator.AdvanceTo(t)
        except RuntimeError as error:  # e.g. the dynamic arm's contact solver diverged
            status = "diverged"
            message = f"t = {t:.2f} s: the simulation failed: {str(error).splitlines()[0]}"
            break
        X_WC = _X_WC(ideal, sub)
        X_TC = X_TW @ X_WC
        if meshcat is not None:
            camera_poses.append(X_WC)
        view = view_port.Eval(sub["ideal_camera"])
        s = features.GetOutputPort("features").Eval(features_context).reshape(-1, 2)
        found = features.GetOutputPort("found").Eval(features_context).astype(bool)
        outside, hidden, partly = view.margin_px < 0, view.hidden, view.hidden
        touching = view.margin_px < view.radius_px + BORDER_TOUCH_PX
        if system.sensor is not None:  # rendered: the label image is the ground truth
            rgba, label = render_images(system.sensor, context)
            if frame == 0:
                recorder.images = {**(recorder.images or {}), "first": rgba}
            recorder.images["last"] = rgba
            visible = _visible_fractions(label, view)
            hidden, partly = visible < MOSTLY_HIDDEN, visible < PARTLY_HIDDEN
            hidden &= ~touching  # a mark cut by the border is not hidden by the target
            log.visible_fraction.append(visible)
        log.add_frame(t, s, system.source.GetOutputPort("s_star").Eval(sub["source"])
                      .reshape(-1, 2), X_TC, hidden, view)
        if on_frame is not None and system.sensor is not None:
            on_frame(t, rgba, log.s[-1], log.s_star[-1], s_star)
        log.T_c.append(system.controller.GetOutputPort("T_c").Eval(sub["controller"]).copy())
        log.qdot.append(system.controller.GetOutputPort("qdot").Eval(sub["controller"]).copy())
        log.q.append(system.q(context).copy())
        status, message = supervisor.check(t, s, found, outside, hidden,
                                           np.linalg.norm(X_TC[:3, 3]), touching=touching,
                                           partly_hidden=partly, view=view)
        if status is None:  # the controller could not compute a command (it stopped the arm)
            failure = system.controller.GetOutputPort("failure").Eval(sub["controller"])
            if failure:
                status, message = ("reconstruction_failed",
                                   f"t = {t:.2f} s (frame {frame}): {failure}")
        if status is None:  # the arm cannot move the camera as commanded
            status, message = _joint_limit_status(system, sub, t, T, log.q[-1])
        if progress is not None:
            progress(t, duration_s + ctrl.converged_hold_s if duration_s > 0 else None,
                     duration_s + ctrl.timeout_s)
        if status is not None:
            break
    if meshcat is not None:
        p_WC = system.station.X_WT[:3, :3] @ np.array(log.p_TC).T + system.station.X_WT[:3, 3:]
        meshcat.SetLine("paths/executed", p_WC.copy(), 3.0, FOLLOWED_RGBA)
        if system.visualizer is not None:
            system.visualizer.StopRecording()
            animate_camera(meshcat, **frustum_camera(scenario), X_WC_frames=camera_poses,
                           times_s=log.t_s,
                           points_W=scene_points(scenario, system.station.X_WT, p_WC.T))
            system.visualizer.PublishRecording()
    if status is None:
        raise AssertionError("the supervisor ends every run before the frame budget")
    return recorder.finish(status, message, task)


def _joint_limit_status(system, sub, t_s, period_s, q) -> tuple[str | None, str]:
    """("joint_limit", why) when keeping a joint inside its limits changed this frame's
    command (IbvsController's ``joint_limit`` port), else (None, "")."""
    hit = system.controller.GetOutputPort("joint_limit").Eval(sub["controller"]) > 0
    if not hit.any():
        return None, ""
    plant = system.station.plant
    names = {plant.get_joint(i).position_start(): plant.get_joint(i).name()
             for i in plant.GetJointIndices(system.station.arm)
             if plant.get_joint(i).num_positions() == 1}
    low, high = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    parts = []
    for i in np.flatnonzero(hit):
        room = min(q[i] - low[i], high[i] - q[i])
        parts.append(f"joint {i + 1} ({names.get(i, '?')}) at q = {q[i]:.3f} rad, {room:.3f} "
                     f"rad from its limit")
    return "joint_limit", (f"t = {t_s:.2f} s (frame {round(t_s / period_s)}): the arm "
                           f"cannot move the camera as commanded: {'; '.join(parts)}")


def _visible_fractions(label, view) -> np.ndarray:
    """(n,) pixels of each mark's label over its expected area pi (f r / Z)^2 cos(angle)."""
    n = len(view.depth)
    flat = label.ravel()
    marks = flat[(flat >= MARK_LABEL_BASE) & (flat < MARK_LABEL_BASE + n)]
    counts = np.bincount(marks.astype(np.intp) - MARK_LABEL_BASE, minlength=n)
    expected = np.pi * view.radius_px**2 * np.clip(view.view_cos, 0.0, 1.0)
    return np.where(expected > 0, counts / np.maximum(expected, 1e-9), 0.0)


def _X_WC(ideal, sub) -> np.ndarray:
    return ideal.GetOutputPort("X_WC").Eval(sub["ideal_camera"]).reshape(4, 4)

