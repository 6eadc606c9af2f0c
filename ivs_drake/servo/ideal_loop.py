"""The closed loop with an ideal camera, without Drake.

The true marks are projected through the true camera (optionally with pixel noise; with
scenario.truth its intrinsics and mount differ from the model the method uses);
which marks are hidden is decided by ray casting against the target's plates (ground
truth the method never sees). The camera moves exactly with the commanded twist,
held over each video period. This is the paper's ideal velocity-controlled robot.
The commanded twist moves the nominal camera frame C (the method's model of where the
camera is); the true camera rides on it with the mount error X_CC', like the paper's
hand-eye calibration error. The logged p_TC is the nominal frame's.
"""

from __future__ import annotations

import math

import numpy as np

from ..core._checks import as_finite_array, check_rotation
from ..core.camera import project
from ..core.laws import law_spec
from ..core.pose import twist_displacement
from ..core.potentials import border_margins
from ..core.raycast import RayCaster
from ..core.rotation import rotation_from_thetau_unchecked
from ..core.servo import Reference
from ..core.timing import SampledReference
from ..scenario import Scenario
from .planning import plan_task
from .records import RunRecorder, RunResult
from .supervisor import RUN_STATUSES, lost_status  # noqa: F401 (re-exported)
from .task import servo_law, supervisor
from .true_camera import TrueCamera, exact_camera


def planned_camera_poses(X_TD, Y, d_star_m: float) -> np.ndarray:
    """X_TC_k (N, 4, 4) of the planned configurations Y (N, 6) = [t; theta*u] with the
    distance d* (metres) (docs/method.md sec. 5, joint space): X_TC_k = X_TD X_DC_k, with
    R_DC_k = exp([theta*u_k]_x) and p_DC_k = d* t_k; X_TD (4, 4) the desired pose in the
    frame T (any frame: the result is in it).

    All poses at once (Rodrigues on the batch); ValueError for a Y not finite (N, 6), an
    X_TD not a finite (4, 4) pose with a rotation block, or a d_star_m not finite.
    """
    Y = as_finite_array(Y, "Y", (None, 6))
    X_TD = as_finite_array(X_TD, "X_TD", (4, 4))
    check_rotation(X_TD[:3, :3], "X_TD rotation")
    if not math.isfinite(d_star_m):
        raise ValueError(f"d_star_m must be finite, got {d_star_m}")
    X_DC = np.zeros((len(Y), 4, 4))
    X_DC[:, :3, :3] = rotation_from_thetau_unchecked(Y[:, 3:])
    X_DC[:, :3, 3] = d_star_m * Y[:, :3]
    X_DC[:, 3, 3] = 1.0
    return X_TD @ X_DC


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


def run_ideal(scenario: Scenario, controller: str | None = None,
              potentials: str | None = None) -> RunResult:
    """Plan (for a law that tracks a plan: "planned") and servo with an ideal camera until
    a status is reached.

    Args:
        scenario: the task; controller (a registered law, :mod:`ivs_drake.core.laws`)
            overrides scenario.control.law and potentials scenario.planner.potentials
            ("both", "visibility", "none").

    The classic IBVS baselines use the true depths Z (current) and Z* (desired) in L: the
    most favourable case for them. The planned law and "pbvs" (which reconstructs R_DC
    and p_DC / d* from s* and s at every frame, :func:`pbvs_from_images`) use only what
    the method knows; a frame whose reconstruction fails stops the run with the status
    "reconstruction_failed".
    """
    controller = scenario.control.law if controller is None else controller
    spec = law_spec(controller)
    recorder = RunRecorder(controller)
    log, finish = recorder.log, recorder.finish
    camera = TrueCamera(scenario)
    X_TC = scenario.X_TC_initial()
    desired, initial = camera.view(scenario.X_TD()), camera.view(X_TC)  # teaching by showing
    s_star, Z_star, s_initial = desired.uv, desired.depth, initial.uv
    recorder.s_goal = s_star

    for name, view in (("desired", desired), ("initial", initial)):
        if not view.found.all():  # the definitions of the loop (supervisor.lost_status)
            status, message = lost_status(view.found, view.margin_px < 0, view.hidden,
                                          view=view, image_size_px=camera.size,
                                          part_names=tuple(scenario.occluder_names()))
            return finish(status, f"the {name} image: {message}")
    task = None
    if spec.tracks_plan:
        task = plan_task(scenario, s_star, s_initial, potentials)
        if not task.plan.ok:
            return finish(task.plan.status, f"plan failed: {task.plan.message}", task)
    recorder.loop_starts()
    return _servo(scenario, camera, controller, task, X_TC, s_star, Z_star, log, finish)


def _servo(scenario, camera, controller, task, X_TC, s_star, Z_star, log, finish):
    """The video-rate loop: observe, check, command (:meth:`ServoLaw.twist`), move."""
    T = scenario.camera.period_s
    law = servo_law(scenario, controller, s_star, Z_star)
    depths = law.spec.uses_depths
    duration = task.trajectory.duration_s if task else 0.0
    watch = supervisor(scenario, s_star, duration, np.linalg.norm(X_TC[:3, 3]))
    if task:
        sampled = SampledReference(task.trajectory, T)
        law.prepare(sampled.references)  # the tracking law's models, one batch
        reference_at = sampled.reference
    else:
        hold = Reference.hold(s_star)
        reference_at = lambda t: hold  # the classic laws: a constant reference
    for frame in range(watch.frame_budget):
        t = frame * T
        view = camera.view(X_TC)
        s = np.where(view.found[:, None], view.uv, np.nan)  # as Drake's
        reference = reference_at(t)
        log.add_frame(t, s, reference, X_TC, view.hidden, view)
        # A mark behind the camera is outside the image (margin -inf): fov_exit, as in Drake.
        status, message = watch.check(t, s, view.found, view.margin_px < 0, view.hidden,
                                      np.linalg.norm(X_TC[:3, 3]), view=view)
        if status is None:
            T_c, failure = law.twist(s, view.found, reference,
                                     view.depth if depths else None)
            if failure:
                status, message = "reconstruction_failed", \
                    f"t = {t:.2f} s (frame {frame}): {failure}"
        if status is not None:
            log.T_c.append(np.zeros(6))  # safe stop
            return finish(status, message, task)
        log.T_c.append(T_c)
        X_TC = X_TC @ twist_displacement(T_c, T)
    raise AssertionError("the supervisor ends every run before the frame budget")
