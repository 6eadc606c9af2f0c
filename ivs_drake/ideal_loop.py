"""The closed loop with an ideal camera, without Drake (issue: planner and timing law).

The true marks are projected through the true camera (optionally with pixel noise);
which marks are hidden is decided by ray casting against the target's plates (ground
truth the method never sees). The camera moves exactly with the commanded twist,
held over each video period. This is the paper's ideal velocity-controlled robot.
"""

from __future__ import annotations

import time

import numpy as np

from .core.camera import border_margin, project
from .core.control import ibvs_law, tracking_law
from .core.pose import invert_pose, make_pose, transform_points, twist_displacement
from .core.potentials import occlusion_distances
from .core.raycast import Plate, hidden_marks
from .core.rotation import rotation_from_thetau
from .planning import plan_task
from .results import RunLog, RunResult
from .scenario import Scenario
from .supervisor import RUN_STATUSES, Supervisor  # noqa: F401 (re-exported)

CONTROLLERS = ("planned", "ibvs-current", "ibvs-desired", "ibvs-mean")


class _TrueCamera:
    """Projects the true marks from a camera pose and says which ones are hidden."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator):
        self.K = scenario.camera.intrinsics().K
        self.size = (scenario.camera.width_px, scenario.camera.height_px)
        self.p_TM = scenario.p_TM()
        self.mark_part = scenario.mark_part_index()
        self.plates = [Plate(name, vertices, normal) for name, (vertices, normal)
                       in zip(scenario.part_names(), scenario.plates())]
        self.pairs, self.parts = scenario.guarded_pair_indices(), scenario.part_points()
        self.noise_px, self.rng = scenario.noise_px, rng
        self.mark_normals = np.array([self.plates[k].normal for k in self.mark_part])

    def view_angle_deg(self, X_TC) -> float:
        """Largest angle (degrees) between a mark's plate normal and the mark-to-camera ray."""
        ray = X_TC[:3, 3] - self.p_TM
        cos = np.einsum("ij,ij->i", ray, self.mark_normals) / np.linalg.norm(ray, axis=1)
        return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max())

    def observe(self, X_TC):
        """(uv (n, 2), depths Z (n,), hidden (n,)); uv None when a mark is behind."""
        p_CM = transform_points(invert_pose(X_TC), self.p_TM)
        hidden, _ = hidden_marks(X_TC[:3, 3], self.p_TM, self.mark_part, self.plates)
        if np.any(p_CM[:, 2] <= 0):
            return None, p_CM[:, 2], hidden
        uv = project(p_CM, self.K)
        if self.noise_px > 0:
            uv = uv + self.rng.normal(scale=self.noise_px, size=uv.shape)
        return uv, p_CM[:, 2], hidden


def planned_camera_poses(X_TD, Y, d_star_m: float) -> np.ndarray:
    """X_TC_k (N, 4, 4) of the planned configurations Y (N, 6) with the distance d*
    (METHOD.md sec. 5, joint space): X_TC_k = X_TD X_DC_k, p_DC_k = d* t_k."""
    X = np.empty((len(Y), 4, 4))
    for k, Y_k in enumerate(np.asarray(Y)):
        X[k] = X_TD @ make_pose(rotation_from_thetau(Y_k[3:]), d_star_m * Y_k[:3])
    return X


def hidden_along_plan(scenario: Scenario, Y) -> np.ndarray:
    """Ground truth (N, n) bool: mark j hidden at the planned pose k, placed with the TRUE
    d* (the planner never sees this; it is how a plan is judged)."""
    camera = _TrueCamera(scenario, np.random.default_rng(0))
    poses = planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m())
    return np.array([camera.observe(X_TC)[2] for X_TC in poses])


def run_ideal(scenario: Scenario, controller: str | None = None,
              potentials: str | None = None) -> RunResult:
    """Plan (for "planned") and servo with an ideal camera until a status is reached.

    Args:
        scenario: the task; controller overrides scenario.control.law and potentials
            scenario.planner.potentials ("both", "visibility", "none").

    The baselines use the true depths Z (current) and Z* (desired) in L: the most
    favourable case for them. The planned law uses only what the method knows.
    """
    controller = scenario.control.law if controller is None else controller
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    start = time.perf_counter()
    camera = _TrueCamera(scenario, np.random.default_rng(scenario.noise_seed))
    X_TC = scenario.X_TC_initial()
    s_star, Z_star, _ = camera.observe(scenario.X_TD())  # teaching by showing
    s_initial, _, hidden0 = camera.observe(X_TC)
    log = RunLog()

    def finish(status, message, task=None):
        return RunResult(status, message, controller, task, log.arrays(),
                         time.perf_counter() - start)

    if hidden0.any():
        return finish("occluded", f"marks {_mark_ids(hidden0)} hidden in the initial image")
    task = None
    if controller == "planned":
        task = plan_task(scenario, s_star, s_initial, potentials)
        if not task.plan.ok:
            return finish(task.plan.status, f"plan failed: {task.plan.message}", task)
    return _servo(scenario, camera, controller, task, X_TC, s_star, Z_star, log, finish)


def _servo(scenario, camera, controller, task, X_TC, s_star, Z_star, log, finish):
    """The video-rate loop: observe, check, command, move."""
    ctrl, T = scenario.control, scenario.camera.period_s
    K, d_star_est = camera.K, scenario.d_star_estimate_m
    duration = task.trajectory.duration_s if task else 0.0
    supervisor = Supervisor(s_star, duration, ctrl.converged_error_px, ctrl.converged_hold_s,
                            ctrl.timeout_s, ctrl.divergence_factor * np.linalg.norm(X_TC[:3, 3]),
                            T)
    for frame in range(int(np.ceil((duration + ctrl.timeout_s) / T)) + 2):
        t = frame * T
        s, Z, hidden = camera.observe(X_TC)
        if s is None:
            return finish("diverged", f"t = {t:.2f} s: a mark is behind the camera", task)
        margins = border_margin(s, *camera.size)
        s_ref = task.trajectory.s_star(t) if task else s_star
        log.t_s.append(t)
        log.s.append(s)
        log.s_star.append(s_ref)
        log.p_TC.append(X_TC[:3, 3].copy())
        log.hidden.append(hidden)
        log.border_margin_px.append(margins.min())
        log.occlusion_distance_px.append(occlusion_distances(s, camera.pairs, camera.parts))
        log.view_angle_deg.append(camera.view_angle_deg(X_TC))
        # The ideal extractor finds every mark that is inside the image and not hidden.
        found = (margins >= 0) & ~hidden
        status, message = supervisor.check(t, s, found, margins, hidden,
                                           np.linalg.norm(X_TC[:3, 3]))
        if status is not None:
            log.T_c.append(np.zeros(6))  # safe stop
            return finish(status, message, task)
        if task:
            T_c = tracking_law(s, s_ref, task.trajectory.s_star_dot(t),
                               task.trajectory.rho_star(t), d_star_est, K, ctrl.lambda_per_s)
        else:
            T_c = ibvs_law(s, s_star, Z, Z_star, K, ctrl.lambda_per_s,
                           controller.removeprefix("ibvs-"))
        log.T_c.append(T_c)
        X_TC = X_TC @ twist_displacement(T_c, T)
    raise AssertionError("the supervisor ends every run before the frame budget")


def _mark_ids(mask) -> list[int]:
    """1-based mark numbers (the paper's) of a boolean mask."""
    return [int(i) + 1 for i in np.flatnonzero(mask)]
