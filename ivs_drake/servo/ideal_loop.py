"""The closed loop with an ideal camera, without Drake.

The true marks are projected through the true camera (with scenario.truth its intrinsics
and mount differ from the model the method uses); the measured features get the pixel
noise of their frame (:mod:`ivs_drake.core.pixel_noise`: the noise Drake's loops draw for
the same seed and frame, and the taught s* a stream of its own);
which marks are hidden is decided by ray casting against the target's plates (ground
truth the method never sees). The camera moves exactly with the commanded twist,
held over each video period. This is the paper's ideal velocity-controlled robot.
The commanded twist moves the nominal camera frame C (the method's model of where the
camera is); the true camera rides on it with the mount error X_CC', like the paper's
hand-eye calibration error. The logged p_TC is the nominal frame's.
"""

from __future__ import annotations

import numpy as np

from ..core.laws import law_spec
from ..core.pixel_noise import TAUGHT_FRAME, with_frame_noise
from ..core.pose import twist_displacement
from ..core.servo_law import Reference
from ..core.timing import SampledReference
from ..scenario import Scenario
from .planning import plan_task
from .records import RunRecorder, RunResult
from .supervisor import RUN_STATUSES, lost_status  # noqa: F401 (re-exported)
from .task import servo_law, supervisor
from .true_camera import TrueCamera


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
    noise_seed, noise_px = scenario.noise_seed, scenario.noise_px
    s_star = with_frame_noise(desired.uv, noise_seed, TAUGHT_FRAME, noise_px)
    s_initial = with_frame_noise(initial.uv, noise_seed, 0, noise_px)  # frame 0's
    Z_star = desired.depth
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
        uv = with_frame_noise(view.uv, scenario.noise_seed, frame, scenario.noise_px)
        s = np.where(view.found[:, None], uv, np.nan)  # as Drake's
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
