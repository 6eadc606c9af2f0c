"""A visual-servoing scenario as typed data (pure Python: no pydrake).

A :class:`Scenario` is a tree of frozen dataclasses: the target (parts = planes with
their marks and the plate carrying them), the camera, the desired and initial camera
poses, the planner's and the controller's parameters (docs/method.md sec. 5-9). Units are in
the field names (``_m``, ``_rad``, ``_px``, ``_s``, ``_per_s``). Frames: T is the target
frame, D the desired camera frame, C the current camera frame (+z optical axis).

Poses are ``X_TD`` and ``X_TC_initial``: a translation (metres, the origin of the
camera expressed in T) and the theta*u vector (radians, theta in [0, pi]) of R_TD / R_TC.

Constructing or ``dataclasses.replace``-ing a Scenario runs the value checks of every
section and those across sections (:mod:`.consistency`); types are checked only by the
loader (:mod:`.loader`: :func:`~.loader.load_scenario`, :func:`~.loader.with_overrides`),
which raises ValueError naming the file and the dotted field path, e.g.
``paper.yaml: planner.gamma: must be > 0, got -1.0``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace

import numpy as np
import yaml

from ..core.camera import Intrinsics, project
from ..core.guarded_pairs import pairs_behind_planes
from . import consistency
from .control_config import ControlConfig
from .planner_config import PlannerConfig
from .reconstruction_config import ReconstructionConfig
from .robot_config import RobotConfig
from .run_config import RunConfig
from .sensor_config import TruthConfig, VisionConfig
from .typed_yaml import FieldError, to_data
from .types import PinholeCameraConfig, Pose, Poses, Target, Vec3, check_name, check_positive
from .workcell_config import WorkcellConfig

MAX_NOISE_PX = 10.0  # noise_px


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs. d_star_estimate_m is the rough d* given to the method.
    ``robot`` (the arm's placement) is needed by the Drake diagram only; without a robot
    section it is the default :class:`RobotConfig` (the base placed automatically), and
    ``robot: null`` says there is no arm. ``reconstruction``: what decides a planar
    target's reconstruction (:class:`ReconstructionConfig`). ``workcell``: the table and
    obstacles around the arm and the target (:class:`WorkcellConfig`). ``run``: how a Drake
    run simulates the camera (:class:`~.run_config.RunConfig`). ``truth``: how
    the real camera differs from ``camera`` and the nominal frame (default: not at all);
    the desired and initial poses are validated with the model camera.

    Bounds: 0 <= noise_seed < 2**63; noise_px <= MAX_NOISE_PX (10 px); d_star_estimate_m
    within a factor D_STAR_FACTOR (10) of the true d* (from the geometry); the checks across
    sections are :mod:`.consistency`'s.

    Required: name, target, poses and d_star_estimate_m. d_star_estimate_m has no default:
    it is what the user knows of the distance from the desired camera to the reference
    plane (the method scales its reconstruction by it, docs/method.md sec. 9.9), and the
    only value a loader could derive, the true d*, is ground truth the method must not be
    given. Every other section defaults (camera, planner, control: the paper's values;
    vision, truth: see their classes; camera, planner and control are keyword-only)."""

    name: str
    target: Target
    camera: PinholeCameraConfig = dataclasses.field(default=PinholeCameraConfig(), kw_only=True)
    poses: Poses
    d_star_estimate_m: float
    planner: PlannerConfig = dataclasses.field(default=PlannerConfig(), kw_only=True)
    control: ControlConfig = dataclasses.field(default=ControlConfig(), kw_only=True)
    noise_px: float = 0.0
    noise_seed: int = 0
    description: str = ""
    robot: RobotConfig | None = RobotConfig()  # noqa: RUF009 (frozen). None: no arm
    vision: VisionConfig = VisionConfig()  # noqa: RUF009 (frozen)
    truth: TruthConfig = TruthConfig()  # noqa: RUF009 (frozen)
    reconstruction: ReconstructionConfig = ReconstructionConfig()  # noqa: RUF009 (frozen)
    workcell: WorkcellConfig = WorkcellConfig()  # noqa: RUF009 (frozen)
    run: RunConfig = RunConfig()  # noqa: RUF009 (frozen)

    def __post_init__(self):
        check_name(self, "name")
        check_positive(self, "d_star_estimate_m")
        if not 0 <= self.noise_px <= MAX_NOISE_PX:
            raise FieldError("noise_px", f"must be in [0, {MAX_NOISE_PX:g}] px, got "
                             f"{self.noise_px}")
        if self.noise_seed < 0:
            raise FieldError("noise_seed", f"must be >= 0, got {self.noise_seed}")
        consistency.check_control(self)
        consistency.check_image_margins(self)
        consistency.check_guarded_pairs(self)
        consistency.check_poses(self)
        self.workcell.check_clear_of_target(self)
        consistency.check_obstacle_colours(self)
        consistency.check_d_star_estimate(self)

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

    def occluder_names(self) -> list[str]:
        """What may hide a mark, in the order of the true camera's ``hidden_by`` indices:
        the parts' names, then "obstacle NAME" for each obstacle and "the table"."""
        cell = self.workcell
        return (self.part_names() + [f"obstacle {o.name}" for o in cell.obstacles]
                + (["the table"] if cell.table else []))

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
        another part's plate, as the desired camera sees it
        (:func:`ivs_drake.core.guarded_pairs.pairs_behind_planes`)."""
        ids, parts = self.mark_ids(), self.part_names()
        if self.planner.guarded_pairs != "auto":
            return [(ids.index(m), parts.index(p)) for m, p in self.planner.guarded_pairs]
        plates = self.plates()
        return pairs_behind_planes(self.p_TM(), self.mark_part_index(),
                                   [vertices.mean(axis=0) for vertices, _ in plates],
                                   [normal for _, normal in plates], self.X_TD()[:3, 3])

    def guarded_pair_names(self, pairs=None) -> list[tuple[int, str]]:
        """0-based (mark, part) pairs (default: :meth:`guarded_pair_indices`) as (mark id,
        part name)."""
        ids, parts = self.mark_ids(), self.part_names()
        pairs = self.guarded_pair_indices() if pairs is None else pairs
        return [(ids[j], parts[k]) for j, k in pairs]

    def X_WT(self) -> np.ndarray:
        """The target's pose in the world W (4, 4): the robot section's, or the identity
        without an arm (W is then T)."""
        return np.eye(4) if self.robot is None else self.robot.X_WT.X()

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
    def true_camera_config(self) -> PinholeCameraConfig:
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
