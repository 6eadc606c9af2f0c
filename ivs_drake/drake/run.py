"""Run the servoing diagram to a status.

The way Drake runs systems: everything that happens before the arm moves is done first
(:func:`ivs_drake.drake.prepare.prepare_run`: inverse kinematics, teaching by showing,
the first image, the plan and its joint-path check); the diagram is built with the plan
(:func:`ivs_drake.drake.diagram.make_servo_diagram`); then one ``Simulator.AdvanceTo``
runs it, and the simulator's monitor asks the :class:`~ivs_drake.servo.supervisor.Supervisor`
at every video frame, ending the run with its status. The per-frame record comes from the
diagram's loggers. Ground truth for the status and the log: the IdealCamera (projection,
ray casting), in a rendered run with scenario.truth.label_image the label image
(:mod:`.ground_truth`), and the SceneGraph's signed distances
(:mod:`.systems.clearance_monitor`: the status "collision").
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import EventStatus

from ..core.frames import frame_index, is_frame_time
from ..core.pose import invert_pose, make_pose, transform_points
from ..core.servo_law import Reference
from ..scenario import Scenario
from ..servo.records import RunRecorder, RunResult
from ..servo.task import servo_law, supervisor
from .diagram import ServoDiagram, make_servo_diagram
from .ground_truth import frame_truth
from .joint_path_check import planned_world_poses
from .prepare import prepare_run, with_run_options
from .task_setup import RunSetup, exact_camera
from .visualization import (
    FOLLOWED_RGBA,
    PLANNED_RGBA,
    animate_camera,
    draw_camera_poses,
    frustum_camera,
    scene_points,
)


def run_drake(scenario: Scenario, *, mode: str | None = None, controller: str | None = None,
              potentials: str | None = None, planner: str | None = None,
              meshcat: Meshcat | None = None, progress=None, on_frame=None) -> RunResult:
    """Simulate the task in the Drake diagram and return its status and log.

    The run is the scenario's: mode, controller, potentials and planner, when given,
    override its fields run.mode, control.law, planner.potentials and planner.method
    (:func:`ivs_drake.scenario.run_config.apply_run_options`, which refuses an unknown
    value), after its arm's base is placed (robot.X_WBase None: the search places it for
    the scenario as given).

    Args:
        mode: "rendered" (RgbdSensor + OpenCV) or "ideal" (IdealCamera). A rendered run
            keeps its desired (taught), first and last colour images in ``images``, and
            calls on_frame(t_s, rgba, s, s_ref, s_goal) (if given) with every frame:
            the colour image, the features found, the reference s*(t) and the taught s*
            (each (n, 2)), e.g. :meth:`ivs_drake.report.video.CameraVideo.add`. Nothing
            else is kept.
        controller: a registered law (:mod:`ivs_drake.core.laws`): "planned",
            "ibvs-current" | "ibvs-desired" | "ibvs-mean", "pbvs" or one registered by a
            plugin. A pbvs frame whose reconstruction fails ends the run with the status
            "reconstruction_failed". potentials: "both" | "visibility" | "none".
        planner: "auto" | "potential-field" | "global"; the joint-path check is the plan's
            ``accept`` test, so a path the arm cannot follow sends "auto" to the global
            stage and the global stage to a new search.
        meshcat: if given, the run is recorded there (robot, target, the planned and the
            executed camera paths); see :func:`ivs_drake.drake.visualization.save_recording`.
        progress: optional callable(t_s, expected_end_s, horizon_s) called after every
            frame: the end expected when the run converges on time (the end of the path
            plus the convergence hold; None without a planned path) and the horizon, the
            end of the path plus the timeout (an upper bound of the run's length).
    """
    scenario = with_run_options(scenario, mode=mode, controller=controller,
                                potentials=potentials, planner=planner)
    recorder = RunRecorder(scenario.control.law)  # (its wall time counts the set-up)
    prepared = prepare_run(scenario)
    scenario, setup = prepared.scenario, prepared.setup
    recorder.joint_limits_rad = prepared.kin.limits
    if setup is None:
        return recorder.finish(prepared.failed.status, prepared.failed.message)
    recorder.images, recorder.s_goal = setup.images or None, setup.s_star
    task = setup.task
    failed = task is not None and not task.plan.ok
    if failed and meshcat is None:
        return recorder.finish(task.plan.status, f"plan failed: {task.plan.message}", task)
    law = servo_law(scenario, scenario.control.law, setup.s_star, setup.Z_star)
    system = make_servo_diagram(
        scenario, law=law, initial_uv=exact_camera(scenario).view(scenario.X_TC_initial()).uv,
        trajectory=task.trajectory if task is not None and not failed else None,
        meshcat=meshcat, X_WD=setup.X_WC_desired)
    try:
        return _run_diagram(scenario, system, law, setup, recorder, failed, progress, on_frame,
                            meshcat)
    finally:
        system.release()  # nothing of the diagram is used after the run


def _run_diagram(scenario, system: ServoDiagram, law, setup: RunSetup, recorder, failed,
                 progress, on_frame, meshcat) -> RunResult:
    """The run of :func:`run_drake` once its diagram is built: the simulation (or, for a
    refused plan, the start alone, for the replay) and the recorder's result."""
    task = setup.task
    law.prepare(system.source.references)  # the tracking law's models at the video frames
    simulator = Simulator(system.diagram)
    # The only continuous state integrates the held joint velocities (piecewise constant):
    # one explicit Euler step per video period is exact.
    ResetIntegratorFromFlags(simulator, "explicit_euler", scenario.camera.period_s)
    system.set_initial_positions(simulator.get_mutable_context(), setup.q_initial)
    if meshcat is not None:
        _draw_plan(meshcat, scenario, setup)
    if failed:  # the replay shows the arm at the start and the refused plan
        simulator.Initialize()
        return recorder.finish(task.plan.status, f"plan failed: {task.plan.message}", task)
    recorder.loop_starts()
    status, message = _simulate(scenario, system, simulator, setup, recorder, progress,
                                on_frame, meshcat)
    return recorder.finish(status, message, task)


def _draw_plan(meshcat, scenario, setup: RunSetup) -> None:
    """The replay's set-up: both camera poses, the view framed on them, the planned path
    (placed with the d* estimate)."""
    X_WT = scenario.robot.X_WT.X()
    draw_camera_poses(meshcat, **frustum_camera(scenario), X_WC_initial=setup.X_WC_initial,
                      X_WC_desired=setup.X_WC_desired,
                      points_W=scene_points(scenario, X_WT, setup.X_WC_initial[:3, 3]))
    if setup.task is not None and len(setup.task.plan.Y):
        X_WC = planned_world_poses(setup.task.plan.Y, setup.X_WC_initial,
                                   scenario.d_star_estimate_m)
        meshcat.SetLine("paths/planned", X_WC[:, :3, 3].T.copy(), 3.0, PLANNED_RGBA)


def _simulate(scenario, system: ServoDiagram, simulator, setup: RunSetup, recorder,
              progress, on_frame, meshcat) -> tuple[str, str]:
    """One AdvanceTo over the frame budget; the monitor ends it with the status."""
    T = scenario.camera.period_s
    task = setup.task
    duration_s = task.trajectory.duration_s if task is not None else 0.0
    X_TW = invert_pose(scenario.robot.X_WT.X())
    distance0 = np.linalg.norm((X_TW @ setup.X_WC_initial)[:3, 3])
    watch = supervisor(scenario, setup.s_star, duration_s, distance0)
    rendered = system.sensor is not None
    outcome = []

    def monitor(context):
        t = context.get_time()
        if not is_frame_time(t, T):
            return EventStatus.DidNothing()  # a plant step between frames (dynamic arm)
        frame = frame_index(t, T)
        status, message = _frame_status(system, context, watch, X_TW, t, frame)
        if rendered and (frame == 0 or on_frame is not None):
            rgba = system.port("color_image", context).data.copy()
            if frame == 0:
                recorder.images = {**(recorder.images or {}), "first": rgba}
            if on_frame is not None:
                on_frame(t, rgba, system.port("features", context).reshape(-1, 2),
                         system.port("s_star", context).reshape(-1, 2), setup.s_star)
        if progress is not None:
            progress(t, watch.expected_end_s, duration_s + watch.timeout_s)
        if status is None:
            return EventStatus.Succeeded()
        outcome.append((status, message))
        return EventStatus.ReachedTermination(system.diagram, message)

    simulator.set_monitor(monitor)
    if meshcat is not None and system.visualizer is not None:
        system.visualizer.StartRecording()
    try:
        simulator.Initialize()  # frame 0
        if not outcome:
            simulator.AdvanceTo((watch.frame_budget - 1) * T)
    except RuntimeError as error:  # e.g. the dynamic arm's contact solver diverged
        t = simulator.get_context().get_time()
        why = str(error).splitlines()[0]
        outcome.append(("diverged", f"t = {t:.2f} s: the simulation failed: {why}"))
    if not outcome:
        raise AssertionError("the supervisor ends every run before the frame budget")
    context = simulator.get_context()
    if rendered:
        recorder.images = {**(recorder.images or {}),
                           "last": system.port("color_image", context).data.copy()}
    _record(system, context, X_TW, recorder.log)
    if meshcat is not None:
        _replay(meshcat, scenario, system, recorder.log)
    return outcome[0]


def _frame_status(system: ServoDiagram, context, watch, X_TW, t, frame):
    """The supervisor's (status, message) of the frame at t, from the exported ports."""
    view = system.port("view", context)
    visible = system.port("visible_fraction", context) if system.label_image else None
    truth = frame_truth(view, visible)
    s = system.port("features", context).reshape(-1, 2)
    found = system.port("found", context).astype(bool)
    X_TC = X_TW @ system.port("X_WC", context).GetAsMatrix4()
    status, message = watch.check(t, s, found, truth.outside, truth.hidden,
                                  np.linalg.norm(X_TC[:3, 3]), touching=truth.touching,
                                  partly_hidden=truth.partly, view=view,
                                  clearance=system.port("clearance", context))
    if status is None:  # the controller could not compute a command (it stopped the arm)
        failure = system.port("failure", context)
        if failure:
            return "reconstruction_failed", f"t = {t:.2f} s (frame {frame}): {failure}"
        return _joint_limit_status(system, context, t, frame)
    return status, message


def _record(system: ServoDiagram, context, X_TW, log) -> None:
    """Fill the run's log from the diagram's loggers (one sample per frame)."""
    times, views = system.log("view", context)
    _, poses = system.log("X_WC", context)
    _, clearances = system.log("clearance", context)
    labelled = system.label_image
    vectors = {name: system.log(name, context)[1].T for name in (
        "features", "s_star", "s_star_dot", "rho_star", "T_c", "qdot", "q")
        + (("visible_fraction",) if labelled else ())}
    for k, (t, view) in enumerate(zip(times, views)):
        visible = vectors["visible_fraction"][k] if labelled else None
        reference = Reference(vectors["s_star"][k].reshape(-1, 2),
                              vectors["s_star_dot"][k].reshape(-1, 2), vectors["rho_star"][k])
        log.add_frame(float(t), vectors["features"][k].reshape(-1, 2), reference,
                      X_TW @ poses[k].GetAsMatrix4(), frame_truth(view, visible).hidden, view)
        log.T_c.append(vectors["T_c"][k])
        log.qdot.append(vectors["qdot"][k])
        log.q.append(vectors["q"][k])
        log.clearance_m.append(clearances[k].distance_m)
        log.clearance_pair.append((clearances[k].name_A, clearances[k].name_B))
        if labelled:
            log.visible_fraction.append(visible)


def _replay(meshcat, scenario, system: ServoDiagram, log) -> None:
    """The executed camera path and the camera's animation, after the recording."""
    X_WT = system.station.X_WT
    p_WC = transform_points(X_WT, np.array(log.p_TC)).T
    meshcat.SetLine("paths/executed", p_WC.copy(), 3.0, FOLLOWED_RGBA)
    if system.visualizer is not None:
        system.visualizer.StopRecording()
        X_WC = [X_WT @ make_pose(R, p) for R, p in zip(log.R_TC, log.p_TC)]
        animate_camera(meshcat, **frustum_camera(scenario), X_WC_frames=X_WC,
                       times_s=log.t_s, points_W=scene_points(scenario, X_WT, p_WC.T))
        system.visualizer.PublishRecording()


def _joint_limit_status(system: ServoDiagram, context, t_s, frame) -> tuple[str | None, str]:
    """("joint_limit", why) when keeping a joint inside its limits changed this frame's
    command (IbvsController's ``joint_limit`` port), else (None, "")."""
    hit = system.port("joint_limit", context) > 0
    if not hit.any():
        return None, ""
    q = system.port("q", context)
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
    return "joint_limit", (f"t = {t_s:.2f} s (frame {frame}): the arm cannot move the camera "
                           f"as commanded: {'; '.join(parts)}")
