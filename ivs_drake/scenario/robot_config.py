"""The scenario's ``robot`` section: the eye-in-hand UR5e of the Drake diagram."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .choices import ArmModel
from .typed_yaml import FieldError, short
from .types import Pose, check_positive

#: Largest robot.collision_clearance_m (m): below the range of the clearance monitor
#: (ivs_drake.drake.systems.clearance_monitor.CLEARANCE_RANGE_M, 0.1 m), which sees no
#: farther.
MAX_COLLISION_CLEARANCE_M = 0.05
MAX_WORLD_M = 10.0  # X_WBase, X_WT, the base search's radii and heights (m)
MAX_BASE_CELLS = 1000  # cells of the base placement search's grid (the default: 24)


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
    :func:`ivs_drake.drake.station.add_arm_drive`: a discrete MultibodyPlant of step
    plant_time_step_s (s), gravity on, the links' published masses; Drake's
    InverseDynamicsController tracks the integrated command [q_d; qdot_d] with the joint
    acceleration gains joint_kp_per_s2 (1/s^2) and joint_kd_per_s (1/s), evaluated every
    plant step; the torques saturate at the UR5e's limits, 150 N m for the base, shoulder and
    elbow, 28 N m for the wrists (models/ur5e.urdf); the camera and the controller read the
    plant's measured q). gravity_compensation: the joint controller's model includes gravity
    (False: it does not, and the arm sags by about M^-1 tau_g / kp; dynamic arm only).
    Bounds: X_WBase, X_WT, the search's radii and heights within MAX_WORLD_M (10 m) of W's
    origin; at most MAX_BASE_CELLS (1000) cells in the search's grid (radii x heights x
    azimuths); damping, sigma_threshold <= 1; ik_max_iters <= 10000; plant_time_step_s in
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
    goal does when less (the closed-form |q3| of :mod:`ivs_drake.drake.workcell_check`,
    docs/method.md sec. 10.3).
    collision_clearance_m: a Drake run ends with the status "collision" at the first frame
    where the arm (its links, the camera body) comes closer than this to anything with a
    collision shape: its own links (those not filtered, models/ur5e.urdf), the target's
    plates (m, in [0, MAX_COLLISION_CLEARANCE_M]; 0: only on contact;
    :mod:`ivs_drake.drake.systems.clearance_monitor`).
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
    collision_clearance_m: float = 0.005

    def __post_init__(self):
        check_positive(self, "damping", "sigma_threshold", "ik_tol_m", "ik_tol_rad", "ik_max_iters",
                  "max_joint_step_rad", "joint_kp_per_s2", "joint_kd_per_s",
                  "plant_time_step_s")
        if self.joint_limit_margin_rad < 0:
            raise FieldError("joint_limit_margin_rad",
                             f"must be >= 0, got {self.joint_limit_margin_rad}")
        for name, high in (("follow_tol_m", 0.05), ("follow_tol_rad", 0.1),
                           ("min_elbow_bend_rad", math.pi / 2),
                           ("collision_clearance_m", MAX_COLLISION_CLEARANCE_M)):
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
        """The poses within MAX_WORLD_M of W's origin and the base placement search's grid
        (class docstring) checked."""
        for name in ("X_WBase", "X_WT"):
            pose = getattr(self, name)
            if pose is not None and not math.hypot(*pose.translation_m) <= MAX_WORLD_M:
                raise FieldError((name, "translation_m"), f"must be within {MAX_WORLD_M:g} m "
                                 f"of the world's origin (the arm reaches less than a metre), "
                                 f"got {short(pose.translation_m)}")
        for name, low in (("base_search_radii_m", 0.0), ("base_search_heights_m", -MAX_WORLD_M)):
            values = getattr(self, name)
            if not values or not all(math.isfinite(v) and low < v <= MAX_WORLD_M
                                     for v in values):
                raise FieldError(name, f"must be a non-empty list of numbers in ({low:g}, "
                                 f"{MAX_WORLD_M:g}] m, got {short(values)}")
        step = self.base_search_azimuth_step_deg
        if not (math.isfinite(step) and 0 < step <= 360):
            raise FieldError("base_search_azimuth_step_deg", f"must be in (0, 360], got {step}")
        cells = len(self.base_search_radii_m) * len(self.base_search_heights_m) \
            * math.ceil(360 / step)
        if cells > MAX_BASE_CELLS:
            raise FieldError("base_search_azimuth_step_deg", f"with {len(self.base_search_radii_m)}"
                             f" radii and {len(self.base_search_heights_m)} heights the search "
                             f"would grade {cells:.3g} cells; at most {MAX_BASE_CELLS}, got a "
                             f"step of {step:g} deg")
        if not self.base_search_path_poses >= 2:
            raise FieldError("base_search_path_poses",
                             f"must be >= 2, got {self.base_search_path_poses}")
