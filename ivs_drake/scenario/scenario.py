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
from ..core.laws import law_spec
from ..core.planner import PlannerParams
from .choices import Planner, Potentials
from .planner_config import GlobalStageConfig, PathConstraintConfig
from .reconstruction_config import ReconstructionConfig
from .robot_config import RobotConfig
from .run_config import RunConfig
from .sensor_config import FOCAL_SCALE_RANGE, TruthConfig, VisionConfig  # noqa: F401
from .typed_yaml import FieldError, from_data, printable, read_yaml, short, to_data
from .types import (  # noqa: F401 (re-exported: the scenario's data types)
    CameraConfig,
    Mark,
    Part,
    Pose,
    Poses,
    Target,
    Vec3,
    check_name,
    check_positive,
)
from .workcell_config import RENDER_GAIN, WorkcellConfig

MAX_TIMEOUT_S = 3600.0  # control.timeout_s
MAX_CONVERGED_FRACTION = 0.05  # control.converged_error_px, of the smaller image side
MAX_NOISE_PX = 10.0  # noise_px
D_STAR_FACTOR = 10.0  # d_star_estimate_m within this factor of the true d*
EPS_RANGE = (1e-4, 1.0)  # planner.eps (a path of length L is resampled at L / eps points)
MAX_STEPS = 1_000_000  # planner.max_steps
MAX_HALVINGS = 64  # planner.max_halvings (eps / 2**64 is below a double's resolution of Y)
MAX_GAIN_PERIODS = 2.0  # control.lambda_per_s * camera.period_s: the sampled loop's stability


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
    Bounds: constraints.border_margin_px < alpha_px < half the smaller image side (checked
    by :class:`Scenario`); eps within EPS_RANGE (1e-4 to 1); max_steps <=
    MAX_STEPS (10**6); max_halvings <= MAX_HALVINGS (64); guarded_pairs name known marks
    and parts, each pair once.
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

    def __post_init__(self):
        super().__post_init__()
        low, high = EPS_RANGE
        if not low <= self.eps <= high:
            raise FieldError("eps", f"must be in [{low:g}, {high:g}] (Y units), got {self.eps}")
        for name, high in (("max_steps", MAX_STEPS), ("max_halvings", MAX_HALVINGS)):
            if getattr(self, name) > high:
                raise FieldError(name, f"must be <= {high}, got {getattr(self, name)}")


@dataclass(frozen=True)
class ControlConfig:
    """IBVS control (docs/method.md sec. 7): gain, convergence test (RMS error held), timeout.

    lambda_per_s: below MAX_GAIN_PERIODS / camera.period_s (50 1/s at 25 Hz; checked by
    :class:`Scenario`): the command is held a frame, so the error goes e -> (1 - lambda
    period_s) e a frame, which diverges beyond. converged_error_px: at most
    MAX_CONVERGED_FRACTION (5 %) of the smaller image side (checked by :class:`Scenario`); converged_hold_s < timeout_s (the run could never
    converge); timeout_s <= MAX_TIMEOUT_S (an hour: a stalled run ends).

    law: "planned" tracks the planned trajectory (sec. 5); "ibvs-current", "ibvs-desired",
    "ibvs-mean" are classic IBVS to s* with L at the current features, the desired ones or
    their mean; "pbvs": position-based servoing from the same scaled reconstruction (the
    baselines); or a law registered by a plugin (:mod:`ivs_drake.core.laws`, loaded before
    the scenario). A run has diverged when the camera is farther from the
    target's origin than divergence_factor times its initial distance.

    Defaults (paper.yaml's): lambda_per_s 10 1/s, converged_error_px 0.5 px held
    converged_hold_s 1 s, timeout_s 60 s, law "planned", divergence_factor 3.
    """

    lambda_per_s: float = 10.0
    converged_error_px: float = 0.5
    converged_hold_s: float = 1.0
    timeout_s: float = 60.0
    law: str = "planned"
    divergence_factor: float = 3.0

    def __post_init__(self):
        try:
            law_spec(self.law)
        except ValueError as error:
            raise FieldError("law", str(error).removeprefix("controller ")) from None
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
        period_s = self.camera.period_s
        if not self.control.lambda_per_s * period_s < MAX_GAIN_PERIODS:
            raise FieldError(("control", "lambda_per_s"), f"must be < {MAX_GAIN_PERIODS:g} / "
                             f"camera.period_s = {MAX_GAIN_PERIODS / period_s:g} 1/s (the "
                             "command is held a frame: beyond it the error grows by "
                             f"|1 - lambda period_s| > 1 a frame), got "
                             f"{self.control.lambda_per_s}")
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
        margin = self.planner.constraints.border_margin_px
        if not self.planner.alpha_px > margin:
            raise FieldError(("planner", "alpha_px"), "must be > constraints.border_margin_px "
                             f"(the visibility potential's wall stands there: {margin:g} px), "
                             f"got {self.planner.alpha_px:g}")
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
        self.workcell.check_clear_of_target(self)
        for k, obstacle in enumerate(self.workcell.obstacles):
            if RENDER_GAIN * 255 * max(obstacle.rgba[:3]) >= self.vision.threshold_gray:
                raise FieldError(("workcell", "obstacles", k, "rgba"), "is as bright as a mark "
                                 f"once lit (a channel times {RENDER_GAIN:g} at or above "
                                 f"vision.threshold_gray = {self.vision.threshold_gray:g} of "
                                 "255): its image would be taken for marks")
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
    """Build and validate a Scenario from plain data; ValueError names source and field.
    numpy's floating-point warnings are off while it checks: a huge value that overflows
    there (a norm, a difference) is refused by the check, not reported twice."""
    with np.errstate(all="ignore"):
        return from_data(Scenario, data, source)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a YAML file by path, or a built-in scenario by name (see builtin_scenarios()).
    A name that is both (a file ``paper`` in the current folder) reads the file
    (:func:`shadows_builtin` tells)."""
    if isinstance(name_or_path, str) and name_or_path in builtin_scenarios() \
            and not shadows_builtin(name_or_path):
        source = f"{name_or_path}.yaml"
        path = resources.files("ivs_drake") / "scenarios" / source
    else:
        source = str(name_or_path)
        source = source if len(source) <= 200 else f"{source[:97]}...{source[-100:]}"
        path = Path(name_or_path)
        if not _exists(path) and path.suffix not in (".yaml", ".yml"):
            raise ValueError(f"{printable(source)}: neither a built-in scenario "
                             f"({', '.join(builtin_scenarios())}) nor a file")
    return scenario_from_dict(read_yaml(path, source), source)


def shadows_builtin(name: str) -> bool:
    """True when ``name`` is a built-in scenario's name and a file (anything but a folder)
    there too: :func:`load_scenario` reads the file."""
    return name in builtin_scenarios() and _exists(Path(name)) and not Path(name).is_dir()


def _exists(path: Path) -> bool:
    try:
        return path.exists() or path.is_symlink()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        return False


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
