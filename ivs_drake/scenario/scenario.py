"""A visual-servoing scenario as typed data, loaded from YAML (pure Python: no pydrake).

A :class:`Scenario` is a tree of frozen dataclasses: the target (parts = planes with
their marks and the plate carrying them), the camera, the desired and initial camera
poses, the planner's and the controller's parameters (docs/method.md sec. 5-9). Units are in
the field names (``_m``, ``_rad``, ``_px``, ``_s``, ``_per_s``). Frames: T is the target
frame, D the desired camera frame, C the current camera frame (+z optical axis).

Poses are ``X_TD`` and ``X_TC_initial``: a translation (metres, the origin of the
camera expressed in T) and the theta*u vector (radians, theta in [0, pi]) of R_TD / R_TC.

Loading validates everything and raises ValueError naming the file and the dotted field
path, e.g. ``paper.yaml: planner.gamma: must be > 0, got -1.0``. Constructing or
``dataclasses.replace``-ing a dataclass in Python runs the same value checks (types are
checked only by the loader); :func:`with_overrides` goes through the loader::

    s = load_scenario("paper")
    s2 = with_overrides(s, **{"planner.gamma": 3e3, "control.law": "ibvs-mean"})
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from ..core.camera import Intrinsics, border_margin, project
from ..core.planner import PlannerParams
from .choices import RENDERERS, ArmModel, Controller, Planner, Potentials, Renderer
from .planner_config import GlobalStageConfig, PathConstraintConfig
from .reconstruction_config import ReconstructionConfig
from .typed_yaml import FieldError, from_data, read_yaml, short, to_data
from .types import (  # noqa: F401 (re-exported: the scenario's data types)
    CameraConfig,
    Mark,
    Part,
    Pose,
    Poses,
    Target,
    Vec3,
    check_positive,
)

MAX_TIMEOUT_S = 3600.0  # control.timeout_s
MAX_CONVERGED_FRACTION = 0.05  # control.converged_error_px, of the smaller image side
MAX_NOISE_PX = 10.0  # noise_px
FOCAL_SCALE_RANGE = (0.5, 2.0)  # truth.focal_scale
D_STAR_FACTOR = 10.0  # d_star_estimate_m within this factor of the true d*


@dataclass(frozen=True)
class PlannerConfig(PlannerParams):
    """Path planning in Y = [t; theta*u] (docs/method.md): the potential field's parameters
    (:class:`ivs_drake.core.planner.PlannerParams`: alpha_px, xi_px, l_px, gamma, chi, eps,
    max_steps, divergence_factor, stall, escape, max_halvings, max_step_growth) and how the
    planner is used.

    method: "auto" (the paper's potential field, then the global stage when it fails),
    "potential-field" (stage one alone) or "global" (the global stage alone).
    guarded_pairs: [mark_id, part_name] pairs whose occlusion distance is guarded, or
    "auto": every (mark, part) pair whose mark lies behind the part's plane, found from
    the reconstruction (:func:`ivs_drake.core.path_constraints.auto_guarded_pairs`).
    potentials: the repulsive potentials (:data:`ivs_drake.scenario.choices.POTENTIALS`).
    constraints: the hard constraints of every plan; global_stage: the global search.

    Every field has a default, the paper's values (paper.yaml): alpha_px 40, xi_px 37,
    l_px 20, gamma 1e4, chi 1e3, eps 0.01, max_steps 5000, divergence_factor 3, the core's
    stall test, escape and step control, guarded_pairs "auto", potentials "both".
    Bounds: alpha_px and constraints.border_margin_px < half the smaller image side (checked
    by :class:`Scenario`); guarded_pairs name known marks and parts, each pair once.
    """

    alpha_px: float = 40.0
    xi_px: float = 37.0
    l_px: float = 20.0
    gamma: float = 1e4
    chi: float = 1e3
    eps: float = 0.01
    max_steps: int = 5000
    divergence_factor: float = 3.0
    guarded_pairs: Literal["auto"] | tuple[tuple[int, str], ...] = "auto"
    potentials: Potentials = "both"
    method: Planner = "auto"
    constraints: PathConstraintConfig = PathConstraintConfig()  # noqa: RUF009 (frozen)
    global_stage: GlobalStageConfig = GlobalStageConfig()  # noqa: RUF009 (frozen)


@dataclass(frozen=True)
class ControlConfig:
    """IBVS control (docs/method.md sec. 7): gain, convergence test (RMS error held), timeout.

    converged_error_px: at most MAX_CONVERGED_FRACTION (5 %) of the smaller image side
    (checked by :class:`Scenario`); converged_hold_s < timeout_s (the run could never
    converge); timeout_s <= MAX_TIMEOUT_S (an hour: a stalled run ends).

    law: "planned" tracks the planned trajectory (sec. 5); "ibvs-current", "ibvs-desired",
    "ibvs-mean" are classic IBVS to s* with L at the current features, the desired ones or
    their mean; "pbvs": position-based servoing from the same scaled reconstruction (the
    baselines). A run has diverged when the camera is farther from the
    target's origin than divergence_factor times its initial distance.

    Defaults (paper.yaml's): lambda_per_s 10 1/s, converged_error_px 0.5 px held
    converged_hold_s 1 s, timeout_s 60 s, law "planned", divergence_factor 3.
    """

    lambda_per_s: float = 10.0
    converged_error_px: float = 0.5
    converged_hold_s: float = 1.0
    timeout_s: float = 60.0
    law: Controller = "planned"
    divergence_factor: float = 3.0

    def __post_init__(self):
        check_positive(self, "lambda_per_s", "converged_error_px", "timeout_s")
        if not self.divergence_factor > 1:
            raise FieldError("divergence_factor", f"must be > 1, got {self.divergence_factor}")
        if self.converged_hold_s < 0:
            raise FieldError("converged_hold_s", f"must be >= 0, got {self.converged_hold_s}")
        if self.timeout_s > MAX_TIMEOUT_S:
            raise FieldError("timeout_s", f"must be <= {MAX_TIMEOUT_S:g} s, got {self.timeout_s}")
        if self.converged_hold_s >= self.timeout_s:
            raise FieldError("converged_hold_s", f"must be < timeout_s ({self.timeout_s} s), "
                             f"got {self.converged_hold_s}")


@dataclass(frozen=True)
class RobotConfig:
    """The eye-in-hand arm in the Drake simulation (a UR5e, models/ur5e.urdf).

    X_WBase: pose of the arm's base in the world W, or None (the default): placed by the
    base placement search (:mod:`ivs_drake.drake.base_placement`) over the grid below.
    X_WT: pose of the target frame T in W (default: translation (0, 0, 0.2) m, theta*u
    (pi, 0, 0): the target face up, its -z toward the world's +z).
    q_seed_rad: joint seed of the inverse kinematics of the initial pose (picks the arm's
    branch: shoulder, elbow up, wrist), or None (the default): the inverse kinematics then
    tries a fixed set of seeds covering the shoulder, elbow and wrist branches and keeps
    the best solution (:mod:`ivs_drake.drake.pose_ik`); it does so too when this seed
    fails.
    Base placement search (X_WBase None): base_link upright (on a pedestal), at the
    heights base_search_heights_m (m, world z), at the horizontal distances
    base_search_radii_m (m, > 0) from the target's origin, at the azimuths 0,
    base_search_azimuth_step_deg, ... (deg, in (0, 360]) about it, each base facing the
    target (its +x toward the target's origin); each cell graded along the scenario's
    planned camera path subsampled to base_search_path_poses (>= 2) poses. damping, sigma_threshold: damped least squares of
    qdot = J_C^+ T_c (damping grows as the smallest singular value of J_C falls below
    sigma_threshold). joint_limit_margin_rad: a joint this close to a limit stops moving
    toward it. ik_tol_m, ik_tol_rad, ik_max_iters: inverse kinematics tolerance;
    max_joint_step_rad: largest joint change between two planned poses (larger: a branch
    switch, the plan is refused); follow_tol_m, follow_tol_rad: a planned pose whose inverse
    kinematics stalls (near a singularity) within this of it counts as followed (the
    servo's image feedback absorbs the residual).
    arm_model: "kinematic" (the default, the paper's ideal velocity-controlled robot: joint
    velocities integrated exactly) or "dynamic" (a real velocity-controlled arm,
    :func:`ivs_drake.drake.diagram.add_arm_drive`: a discrete MultibodyPlant of step
    plant_time_step_s (s), gravity on, the links' published masses; Drake's
    InverseDynamicsController tracks the integrated command [q_d; qdot_d] with the joint
    acceleration gains joint_kp_per_s2 (1/s^2) and joint_kd_per_s (1/s), evaluated every
    plant step; the torques saturate at the UR5e's limits, 150 N m for the base, shoulder and
    elbow, 28 N m for the wrists (models/ur5e.urdf); the camera and the controller read the
    plant's measured q). gravity_compensation: the joint controller's model includes gravity
    (False: it does not, and the arm sags by about M^-1 tau_g / kp; dynamic arm only).
    Bounds: damping, sigma_threshold <= 1; ik_max_iters <= 10000; plant_time_step_s in
    [1e-4, 0.1] s; joint_kp_per_s2, joint_kd_per_s > 0 with joint_kp_per_s2 dt^2 +
    2 joint_kd_per_s dt <= 2 (dt = plant_time_step_s: the discrete joint loop is stable
    below 4; half of that keeps it well damped).
    d_star_uncertainty: (low, high) factors by which the true d* may differ from
    d_star_estimate_m: the joint-path check places the planned path at d* estimates over
    this range and refuses only a path that no scale in it lets the arm follow (warning
    when some scale does not); (1, 1) checks the estimate alone.
    min_elbow_bend_rad: the global planning stage searches only configurations whose camera
    pose, placed at the d* estimate, leaves the elbow bent by at least this (rad, in [0,
    pi/2]; 0: up to straight, the edge of the arm's reach), or by what the start or the
    goal does when less (:mod:`ivs_drake.drake.reach`, docs/method.md sec. 10.3).
    """

    X_WBase: Pose | None = None
    X_WT: Pose = Pose((0.0, 0.0, 0.2), (math.pi, 0.0, 0.0))  # noqa: RUF009 (frozen)
    q_seed_rad: tuple[float, float, float, float, float, float] | None = None
    base_search_radii_m: tuple[float, ...] = (0.45, 0.55, 0.65)
    base_search_azimuth_step_deg: float = 45.0
    base_search_heights_m: tuple[float, ...] = (0.3,)
    base_search_path_poses: int = 12
    arm_model: ArmModel = "kinematic"
    plant_time_step_s: float = 0.004
    joint_kp_per_s2: float = 1600.0
    joint_kd_per_s: float = 80.0
    gravity_compensation: bool = True
    damping: float = 0.05
    sigma_threshold: float = 0.05
    joint_limit_margin_rad: float = 0.1
    ik_tol_m: float = 1e-6
    ik_tol_rad: float = 1e-6
    ik_max_iters: int = 100
    max_joint_step_rad: float = 0.5
    d_star_uncertainty: tuple[float, float] = (0.5, 2.0)
    follow_tol_m: float = 0.005
    follow_tol_rad: float = 0.01
    min_elbow_bend_rad: float = 0.2

    def __post_init__(self):
        check_positive(self, "damping", "sigma_threshold", "ik_tol_m", "ik_tol_rad", "ik_max_iters",
                  "max_joint_step_rad", "joint_kp_per_s2", "joint_kd_per_s",
                  "plant_time_step_s")
        if self.joint_limit_margin_rad < 0:
            raise FieldError("joint_limit_margin_rad",
                             f"must be >= 0, got {self.joint_limit_margin_rad}")
        for name, high in (("follow_tol_m", 0.05), ("follow_tol_rad", 0.1),
                           ("min_elbow_bend_rad", math.pi / 2)):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value <= high):
                raise FieldError(name, f"must be in [0, {high:g}], got {value}")
        low, high = self.d_star_uncertainty
        if not (math.isfinite(low) and math.isfinite(high) and 0.1 <= low <= 1.0 <= high <= 10.0):
            raise FieldError("d_star_uncertainty",
                             f"must be (low, high) with 0.1 <= low <= 1 <= high <= 10, got "
                             f"{self.d_star_uncertainty!r}")
        for name, high in (("damping", 1.0), ("sigma_threshold", 1.0), ("ik_max_iters", 10000),
                           ("plant_time_step_s", 0.1)):
            if getattr(self, name) > high:
                raise FieldError(name, f"must be <= {high:g}, got {getattr(self, name)}")
        if self.plant_time_step_s < 1e-4:  # 400 plant steps per video frame already
            raise FieldError("plant_time_step_s", f"must be >= 0.0001 s, got "
                             f"{self.plant_time_step_s}")
        self._check_base_search()
        dt = self.plant_time_step_s  # the joint loop of the dynamic arm, closed every step
        loop = self.joint_kp_per_s2 * dt**2 + 2 * self.joint_kd_per_s * dt
        if not loop <= 2.0:
            raise FieldError("joint_kp_per_s2", f"with joint_kd_per_s {self.joint_kd_per_s:g} "
                             f"and plant_time_step_s {dt:g}: kp dt^2 + 2 kd dt must be <= 2 "
                             f"(the discrete joint loop), got {loop:.3g}")

    def _check_base_search(self) -> None:
        """The base placement search's grid (class docstring) checked."""
        for name, low in (("base_search_radii_m", 0.0), ("base_search_heights_m", -math.inf)):
            values = getattr(self, name)
            if not values or not all(math.isfinite(v) and v > low for v in values):
                raise FieldError(name, f"must be a non-empty list of finite numbers"
                                 f"{' > 0' if low == 0 else ''}, got {short(values)}")
        step = self.base_search_azimuth_step_deg
        if not (math.isfinite(step) and 0 < step <= 360):
            raise FieldError("base_search_azimuth_step_deg", f"must be in (0, 360], got {step}")
        if not self.base_search_path_poses >= 2:
            raise FieldError("base_search_path_poses",
                             f"must be >= 2, got {self.base_search_path_poses}")


@dataclass(frozen=True)
class VisionConfig:
    """Feature extraction (OpenCV): marks are the regions brighter than threshold_gray
    (0-255) with an area in [min_area_px, max_area_px]; a mark is matched to the blob
    nearest its predicted position within gate_px, or reported missing. (The ideal camera
    loses a mark whose disk's image area pi r^2 cos(angle) is outside the same range.)

    What the method assumes of its measurements, to judge the reconstruction
    (:func:`ivs_drake.core.reconstruction.check_reconstruction`, :meth:`Scenario.reconstruction_check`):
    centroid_sigma_px, the error of a centroid per coordinate (px, > 0; model errors such
    as a 10 % focal error included: they cost about 0.3 px of reprojection error) without
    pixel noise, hypot(centroid_sigma_px, noise_px) with it; a reconstruction is refused
    when its RMS reprojection error is more than that noise explains, or when the relative
    standard deviation of some rho*_j at that noise exceeds max_depth_error (a fraction,
    in (0, 10]; e.g. a near-pure rotation)."""

    threshold_gray: float = 128.0
    min_area_px: float = 4.0
    max_area_px: float = 20000.0
    gate_px: float = 20.0
    centroid_sigma_px: float = 0.3
    max_depth_error: float = 0.25

    def __post_init__(self):
        check_positive(self, "min_area_px", "gate_px", "centroid_sigma_px", "max_depth_error")
        for name, high in (("centroid_sigma_px", 10.0), ("max_depth_error", 10.0)):
            if not math.isfinite(getattr(self, name)) or getattr(self, name) > high:
                raise FieldError(name, f"must be finite and <= {high:g}, got "
                                 f"{getattr(self, name)}")
        if not 0 <= self.threshold_gray < 255:
            raise FieldError("threshold_gray", f"must be in [0, 255), got {self.threshold_gray}")
        if self.max_area_px < self.min_area_px:
            raise FieldError("max_area_px", f"must be >= min_area_px, got {self.max_area_px}")


@dataclass(frozen=True)
class TruthConfig:
    """How the real camera differs from the model the method uses (robustness sweeps).

    The method always uses ``camera`` (intrinsics) and the nominal camera frame C on the
    flange; the ground truth (the true camera, the rendered sensor, the taught image s*)
    uses the true camera: intrinsics fx, fy (and skew) times focal_scale (> 0), principal
    point cx, cy plus principal_point_offset_px (px); pose X_CC' of the true camera frame
    C' in the nominal frame C: translation mount_offset_m (metres, in C) and rotation
    theta*u mount_thetau_rad (radians, |theta| <= pi). A mount error is the paper's
    hand-eye calibration error. The default is no error. Bounds: focal_scale within
    FOCAL_SCALE_RANGE (0.5 to 2), |mount_offset_m| <= 1 m, the principal point offset
    within half the image (checked by :class:`Scenario`).

    label_image: how a rendered run knows which marks are hidden (the ground truth the
    supervisor and the log use, never the method). False (the default): by ray casting each
    mark's centre against the target's plates, as in ideal mode. True: from the label image
    rendered beside the colour one at every frame, pixel-exact (each mark's visible fraction
    of its expected area, logged as ``visible_fraction``; a mark is hidden below half of
    it); it costs a second render pass, a fifth to a third of a rendered frame
    (README "Benchmarks").

    renderer: the render engine of a rendered run (the true camera's images):
    "vtk" (the default, headless) or "gl", Drake's RenderEngineGl: faster, but it needs an
    X display (DISPLAY; on a headless machine a virtual one, e.g. Xvfb). Both render the
    same scene with the same lights; their pixels differ slightly (anti-aliasing), so a
    run's features and figures differ a little (the Fig. 7 run: 400 frames against 399),
    not its outcome (tests/drake/test_drake_system.py).
    """

    focal_scale: float = 1.0
    principal_point_offset_px: tuple[float, float] = (0.0, 0.0)
    mount_offset_m: Vec3 = (0.0, 0.0, 0.0)
    mount_thetau_rad: Vec3 = (0.0, 0.0, 0.0)
    label_image: bool = False
    renderer: Renderer = "vtk"

    def __post_init__(self):
        if self.renderer not in RENDERERS:
            raise FieldError("renderer", f"must be one of {', '.join(map(repr, RENDERERS))}, "
                             f"got {short(self.renderer)}")
        if not isinstance(self.label_image, bool):
            raise FieldError("label_image", f"must be a bool, got {short(self.label_image)}")
        low, high = FOCAL_SCALE_RANGE
        if not (isinstance(self.focal_scale, (int, float)) and math.isfinite(self.focal_scale)
                and low <= self.focal_scale <= high):
            raise FieldError("focal_scale", f"must be in [{low:g}, {high:g}], got "
                             f"{short(self.focal_scale)}")
        for name, size in (("principal_point_offset_px", 2), ("mount_offset_m", 3),
                           ("mount_thetau_rad", 3)):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (size,) or not np.all(np.isfinite(value)):
                raise FieldError(name, f"must be {size} finite numbers, got "
                                 f"{short(getattr(self, name))}")
        if math.hypot(*self.mount_offset_m) > 1.0:
            raise FieldError("mount_offset_m", "|mount_offset_m| must be <= 1 m, got "
                             f"{math.hypot(*self.mount_offset_m):.4g} m")
        if np.linalg.norm(self.mount_thetau_rad) > np.pi + 1e-9:
            raise FieldError("mount_thetau_rad", "theta = |mount_thetau_rad| must be <= pi")


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs. d_star_estimate_m is the rough d* given to the method.
    ``robot`` (the arm's placement) is needed by the Drake diagram only; without a robot
    section it is the default :class:`RobotConfig` (the base placed automatically), and
    ``robot: null`` says there is no arm. ``reconstruction``: what decides a planar
    target's reconstruction (:class:`ReconstructionConfig`). ``truth``: how
    the real camera differs from ``camera`` and the nominal frame (default: not at all);
    the desired and initial poses are validated with the model camera.

    Bounds: 0 <= noise_seed < 2**63; noise_px <= MAX_NOISE_PX (10 px); d_star_estimate_m
    within a factor D_STAR_FACTOR (10) of the true d* (from the geometry).

    Required: name, target, poses and d_star_estimate_m. d_star_estimate_m has no default:
    it is what the user knows of the distance from the desired camera to the reference
    plane (the method scales its reconstruction by it, docs/method.md sec. 9.9), and the
    only value a loader could derive, the true d*, is ground truth the method must not be
    given. Every other section defaults (camera, planner, control: the paper's values;
    vision, truth: see their classes; camera, planner and control are keyword-only)."""

    name: str
    target: Target
    camera: CameraConfig = dataclasses.field(default=CameraConfig(), kw_only=True)
    poses: Poses
    d_star_estimate_m: float
    planner: PlannerConfig = dataclasses.field(default=PlannerConfig(), kw_only=True)
    control: ControlConfig = dataclasses.field(default=ControlConfig(), kw_only=True)
    noise_px: float = 0.0
    noise_seed: int = 0
    description: str = ""
    robot: RobotConfig | None = RobotConfig()  # None: no arm
    vision: VisionConfig = VisionConfig()
    truth: TruthConfig = TruthConfig()
    reconstruction: ReconstructionConfig = ReconstructionConfig()  # noqa: RUF009 (frozen)

    def __post_init__(self):
        check_positive(self, "d_star_estimate_m")
        if not 0 <= self.noise_px <= MAX_NOISE_PX:
            raise FieldError("noise_px", f"must be in [0, {MAX_NOISE_PX:g}] px, got "
                             f"{self.noise_px}")
        if self.noise_seed < 0:
            raise FieldError("noise_seed", f"must be >= 0, got {self.noise_seed}")
        side = min(self.camera.width_px, self.camera.height_px)
        if self.control.converged_error_px > MAX_CONVERGED_FRACTION * side:
            raise FieldError(("control", "converged_error_px"), "must be <= "
                             f"{MAX_CONVERGED_FRACTION * side:g} px ({MAX_CONVERGED_FRACTION:.0%} "
                             f"of the image's {side} px), got {self.control.converged_error_px}")
        for k, (offset, size) in enumerate(zip(self.truth.principal_point_offset_px,
                                               (self.camera.width_px, self.camera.height_px),
                                               strict=True)):
            if abs(offset) > size / 2:
                raise FieldError(("truth", "principal_point_offset_px", k),
                                 f"must be within half the image ({size / 2:g} px), got {offset}")
        cam, half = self.camera, min(self.camera.width_px, self.camera.height_px) / 2
        for where, margin_px in ((("planner", "alpha_px"), self.planner.alpha_px),
                                 (("planner", "constraints", "border_margin_px"),
                                  self.planner.constraints.border_margin_px)):
            if margin_px >= half:
                raise FieldError(where, f"must be < half the image ({half:g} px: the "
                                 f"{cam.width_px} x {cam.height_px} px image has no point "
                                 f"farther from its border), got {margin_px:g}")
        self._check_guarded_pairs()
        ids = self.mark_ids()
        for field, X_TC in (("X_TD", self.X_TD()), ("X_TC_initial", self.X_TC_initial())):
            p_CM = (self.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
            behind = [ids[j] for j in np.flatnonzero(p_CM[:, 2] <= 0)]
            if behind:
                raise FieldError(("poses", field), f"marks {behind} are behind the camera")
            margin = border_margin(project(p_CM, cam.intrinsics().K), cam.width_px, cam.height_px)
            if np.any(margin < 0):
                outside = [ids[j] for j in np.flatnonzero(margin < 0)]
                raise FieldError(("poses", field), f"marks {outside} project outside the image")
            for part in self.target.parts:
                if part.normal() @ (X_TC[:3, 3] - part.plate_vertices().mean(axis=0)) <= 0:
                    raise FieldError(("poses", field), f"the camera sees the back of {part.name}")
        d_star = self.d_star_m()
        if not d_star / D_STAR_FACTOR <= self.d_star_estimate_m <= d_star * D_STAR_FACTOR:
            raise FieldError("d_star_estimate_m", f"must be within a factor {D_STAR_FACTOR:g} of "
                             f"the true d* ({d_star:.4g} m), got {self.d_star_estimate_m}")

    def _check_guarded_pairs(self) -> None:
        """Explicit guarded pairs: known mark ids and parts, the mark not on the part, each
        pair once."""
        ids, parts = self.mark_ids(), self.part_names()
        explicit = () if self.planner.guarded_pairs == "auto" else self.planner.guarded_pairs
        for k, (mark_id, part) in enumerate(explicit):
            where = ("planner", "guarded_pairs", k)
            if mark_id not in ids:
                raise FieldError(where, f"unknown mark id {mark_id}")
            if part not in parts:
                raise FieldError(where, f"unknown part {short(part)}")
            if self.mark_part_index()[ids.index(mark_id)] == parts.index(part):
                raise FieldError(where, f"mark {mark_id} belongs to part {part!r}")
            if (mark_id, part) in explicit[:k]:
                raise FieldError(where, f"repeats the pair (mark {mark_id}, part {part!r}) of "
                                 f"guarded_pairs[{explicit.index((mark_id, part))}]")

    # --- marks and parts (marks are indexed 0.. in increasing id order) ---
    def _marks(self) -> list[tuple[int, int, Vec3]]:
        rows = [(m.id, i, m.p_TM_m) for i, part in enumerate(self.target.parts) for m in part.marks]
        return sorted(rows)

    def mark_ids(self) -> list[int]:
        return [row[0] for row in self._marks()]

    def p_TM(self) -> np.ndarray:
        """Mark centres (n, 3) in T, metres, in mark-id order."""
        return np.array([row[2] for row in self._marks()], dtype=float)

    def mark_part_index(self) -> np.ndarray:
        """Part index (n,) of each mark."""
        return np.array([row[1] for row in self._marks()], dtype=int)

    def part_names(self) -> list[str]:
        return [part.name for part in self.target.parts]

    def part_points(self) -> list[np.ndarray]:
        """Per part, the 0-based indices of its marks."""
        owner = self.mark_part_index()
        return [np.flatnonzero(owner == i) for i in range(len(self.target.parts))]

    def reference_part_index(self) -> int:
        return self.part_names().index(self.target.reference_part)

    def reference_indices(self) -> np.ndarray:
        """0-based indices of the marks of the reference plane."""
        return self.part_points()[self.reference_part_index()]

    def guarded_pair_indices(self) -> list[tuple[int, int]]:
        """Guarded pairs as 0-based (mark_index, part_index). For ``guarded_pairs: auto``
        the TRUE ones, from the target's geometry (for ground truth and records; the
        planner finds its own from the reconstruction): every mark behind the plane of
        another part's plate, as the desired camera sees it."""
        ids, parts = self.mark_ids(), self.part_names()
        if self.planner.guarded_pairs != "auto":
            return [(ids.index(m), parts.index(p)) for m, p in self.planner.guarded_pairs]
        owner, p_TM = self.mark_part_index(), self.p_TM()
        side = np.sign([normal @ (self.X_TD()[:3, 3] - vertices.mean(axis=0))
                        for vertices, normal in self.plates()])
        return [(j, k) for j in range(len(ids)) for k, (vertices, normal)
                in enumerate(self.plates())
                if owner[j] != k and side[k] * (normal @ (p_TM[j] - vertices.mean(axis=0))) < 0]

    def guarded_pair_names(self, pairs=None) -> list[tuple[int, str]]:
        """0-based (mark, part) pairs (default: :meth:`guarded_pair_indices`) as (mark id,
        part name)."""
        ids, parts = self.mark_ids(), self.part_names()
        pairs = self.guarded_pair_indices() if pairs is None else pairs
        return [(ids[j], parts[k]) for j, k in pairs]

    def plates(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per part, (plate vertices (m, 3) in T, unit outward normal (3,) in T)."""
        return [(part.plate_vertices(), part.normal()) for part in self.target.parts]

    # --- poses and images ---
    def X_TD(self) -> np.ndarray:
        return self.poses.X_TD.X()

    def X_TC_initial(self) -> np.ndarray:
        return self.poses.X_TC_initial.X()

    def X_DC_initial(self) -> np.ndarray:
        """Initial camera pose in D (4, 4): R_DC, p_DC of docs/method.md sec. 4."""
        return np.linalg.inv(self.X_TD()) @ self.X_TC_initial()

    def project_marks(self, X_TC) -> np.ndarray:
        """Pixel coordinates uv (n, 2) of the mark centres seen from camera pose X_TC."""
        X_TC = np.asarray(X_TC, dtype=float)
        return project((self.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3], self.camera.intrinsics().K)

    def desired_image(self) -> np.ndarray:
        """s* as uv (n, 2): the marks seen from the desired pose."""
        return self.project_marks(self.X_TD())

    def initial_image(self) -> np.ndarray:
        return self.project_marks(self.X_TC_initial())

    def n_star_D(self) -> np.ndarray:
        """Unit normal n* (3,) of the reference plane in D, pointing away from the camera."""
        return -self.X_TD()[:3, :3].T @ self.target.parts[self.reference_part_index()].normal()

    def d_star_m(self) -> float:
        """True d* (metres): distance of D's origin to the reference plane (from geometry)."""
        X_DT = np.linalg.inv(self.X_TD())
        c_D = X_DT[:3, :3] @ self.p_TM()[self.reference_indices()].mean(axis=0) + X_DT[:3, 3]
        return float(self.n_star_D() @ c_D)

    # --- the true camera (TruthConfig) ---
    def true_camera_config(self) -> CameraConfig:
        """The camera section with the TRUE intrinsics (truth.focal_scale, offsets)."""
        t = self.truth
        cam, (du, dv) = self.camera, t.principal_point_offset_px
        return replace(cam, fx_px=cam.fx_px * t.focal_scale, fy_px=cam.fy_px * t.focal_scale,
                       skew_px=cam.skew_px * t.focal_scale, cx_px=cam.cx_px + du,
                       cy_px=cam.cy_px + dv)

    def true_intrinsics(self) -> Intrinsics:
        """The intrinsics of the true camera (the model's ones when truth is default)."""
        return self.true_camera_config().intrinsics()

    def reconstruction_check(self) -> dict:
        """The keyword arguments of :func:`ivs_drake.core.reconstruction.check_reconstruction`
        for this scenario: sigma_px = hypot(vision.centroid_sigma_px, noise_px) and
        max_rho_star_error = vision.max_depth_error."""
        return {"sigma_px": math.hypot(self.vision.centroid_sigma_px, self.noise_px),
                "max_rho_star_error": self.vision.max_depth_error}

    def X_CC_true(self) -> np.ndarray:
        """X_CC' (4, 4): the true camera frame C' in the nominal camera frame C."""
        return Pose(self.truth.mount_offset_m, self.truth.mount_thetau_rad).X()

    # --- serialization ---
    def to_dict(self) -> dict:
        return to_data(self)

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped in ivs_drake/scenarios/*.yaml."""
    folder = resources.files("ivs_drake") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_from_dict(data, source: str = "<dict>") -> Scenario:
    """Build and validate a Scenario from plain data; ValueError names source and field."""
    return from_data(Scenario, data, source)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name (see builtin_scenarios()) or a YAML file by path."""
    if isinstance(name_or_path, str) and name_or_path in builtin_scenarios():
        source = f"{name_or_path}.yaml"
        path = resources.files("ivs_drake") / "scenarios" / source
    else:
        source = str(name_or_path)
        source = source if len(source) <= 200 else f"{source[:97]}...{source[-100:]}"
        path = Path(name_or_path)
        try:
            exists = path.exists()
        except (OSError, ValueError):  # a name too long for the file system, a NUL byte
            exists = False
        if not exists and path.suffix not in (".yaml", ".yml"):
            raise ValueError(f"{source}: neither a built-in scenario "
                             f"({', '.join(builtin_scenarios())}) nor a file")
    return scenario_from_dict(read_yaml(path, source), source)


def with_overrides(scenario: Scenario, **dotted) -> Scenario:
    """A copy with fields replaced by dotted path ("planner.gamma", "target.parts.0.name").

    Goes through the typed loader, so values are type-checked and validated.
    """
    data = scenario.to_dict()
    for key, value in dotted.items():
        *head, last = key.split(".")
        node = data
        try:
            for part in head:
                node = node[int(part)] if isinstance(node, list) else node[part]
            if isinstance(node, list):
                node[int(last)] = value
            elif last in node:
                node[last] = value
            else:
                raise KeyError(last)
        except (KeyError, IndexError, ValueError, TypeError):
            raise ValueError(f"with_overrides: no field {key!r}") from None
    return scenario_from_dict(data, f"{scenario.name} (overrides)")
