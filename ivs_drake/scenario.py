"""A visual-servoing scenario as typed data, loaded from YAML (pure Python: no pydrake).

A :class:`Scenario` is a tree of frozen dataclasses: the target (parts = planes with
their marks and the plate carrying them), the camera, the desired and initial camera
poses, the planner's and the controller's parameters (METHOD.md sec. 5-9). Units are in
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

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from ._typed_yaml import FieldError, from_data, read_yaml, to_data
from .core.camera import Intrinsics, border_margin, project
from .core.rotation import rotation_from_thetau, thetau_from_rotation

Vec3 = tuple[float, float, float]


def _positive(obj, *names: str) -> None:
    for name in names:
        if not getattr(obj, name) > 0:
            raise FieldError(name, f"must be > 0, got {getattr(obj, name)}")


def _plane_basis(n: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes e1, e2 with e1 x e2 = n."""
    e1 = np.cross(n, [0.0, 1.0, 0.0] if abs(n[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.array([e1, np.cross(n, e1)])


@dataclass(frozen=True)
class Mark:
    """A white disk mark: its id (the paper's 1..11) and centre p_TM_m (metres, in T)."""

    id: int
    p_TM_m: Vec3


@dataclass(frozen=True)
class Part:
    """A plane of the target: its marks and the dark plate carrying them.

    normal_T: unit outward normal of the face (toward the cameras), in T.
    plate_T_m: vertices (m >= 3) of the convex plate outline, in T, metres, in the plane.
    """

    name: str
    normal_T: Vec3
    marks: tuple[Mark, ...]
    plate_T_m: tuple[Vec3, ...]

    def __post_init__(self):
        if not self.marks:
            raise FieldError("marks", "needs at least one mark")
        if len(self.plate_T_m) < 3:
            raise FieldError("plate_T_m", f"needs >= 3 vertices, got {len(self.plate_T_m)}")
        if abs(np.linalg.norm(self.normal_T) - 1.0) > 1e-6:
            norm = np.linalg.norm(self.normal_T)
            raise FieldError("normal_T", f"must be a unit vector, |n| = {norm}")

    def normal(self) -> np.ndarray:
        """Unit outward normal (3,) in T."""
        n = np.asarray(self.normal_T, dtype=float)
        return n / np.linalg.norm(n)

    def plate_vertices(self) -> np.ndarray:
        """Plate outline vertices (m, 3) in T, metres."""
        return np.asarray(self.plate_T_m, dtype=float)


@dataclass(frozen=True)
class Target:
    """The object: its parts, the reference plane (METHOD sec. 4) and the mark radius.

    Every mark and plate vertex lies within ``coplanarity_tol_m`` of its part's plane
    (through the plate's centroid, normal ``normal_T``); every mark's disk lies inside
    its convex plate.
    """

    parts: tuple[Part, ...]
    reference_part: str
    mark_radius_m: float
    coplanarity_tol_m: float = 1e-3

    def __post_init__(self):
        _positive(self, "mark_radius_m", "coplanarity_tol_m")
        names = [part.name for part in self.parts]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise FieldError(("parts", i, "name"), f"duplicate part name {name!r}")
        if self.reference_part not in names:
            raise FieldError(
                "reference_part", f"unknown part {self.reference_part!r}; parts: {names}"
            )
        seen = set()
        for i, part in enumerate(self.parts):
            for j, mark in enumerate(part.marks):
                if mark.id in seen:
                    raise FieldError(("parts", i, "marks", j, "id"), f"duplicate mark id {mark.id}")
                seen.add(mark.id)
            self._check_part(i, part)
        if seen != set(range(1, len(seen) + 1)):
            raise FieldError("parts", f"mark ids must be 1..{len(seen)} (the paper's numbering), "
                             f"got {sorted(seen)}")
        n_ref = len(self.parts[names.index(self.reference_part)].marks)
        if n_ref < 3 or (n_ref == 3 and len(seen) < 8):
            raise FieldError("reference_part", "needs >= 4 marks, or 3 and >= 5 others (sec. 3.1)")

    def _check_part(self, i: int, part: Part) -> None:
        n, V = part.normal(), part.plate_vertices()
        c = V.mean(axis=0)
        tol = self.coplanarity_tol_m
        for k, v in enumerate(V):
            if abs((v - c) @ n) > tol:
                off = (v - c) @ n
                raise FieldError(("parts", i, "plate_T_m", k), f"off the plane by {off:.4g} m")
        for j, mark in enumerate(part.marks):
            off = (np.asarray(mark.p_TM_m) - c) @ n
            if abs(off) > tol:
                raise FieldError(
                    ("parts", i, "marks", j, "p_TM_m"),
                    f"mark {mark.id} is {off * 1e3:.3g} mm off the plane of {part.name} "
                    f"(tolerance {tol * 1e3:.3g} mm)",
                )
        q = (V - c) @ _plane_basis(n).T
        edges = np.roll(q, -1, axis=0) - q
        after = np.roll(edges, -1, axis=0)
        turns = edges[:, 0] * after[:, 1] - edges[:, 1] * after[:, 0]
        if not (np.all(turns > 0) or np.all(turns < 0)):
            raise FieldError(("parts", i, "plate_T_m"), "the plate outline is not strictly convex")
        inward = np.sign(turns[0]) * np.column_stack([-edges[:, 1], edges[:, 0]])
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        for j, mark in enumerate(part.marks):
            m = (np.asarray(mark.p_TM_m) - c) @ _plane_basis(n).T
            depth = np.min(np.sum((m - q) * inward, axis=1))
            if depth < self.mark_radius_m:
                raise FieldError(
                    ("parts", i, "marks", j, "p_TM_m"),
                    f"mark {mark.id}'s disk is not inside the plate of {part.name} "
                    f"(centre {depth * 1e3:.3g} mm inside its nearest edge, radius "
                    f"{self.mark_radius_m * 1e3:.3g} mm)",
                )


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole intrinsics of the vision model (core.camera convention) and video period."""

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int
    period_s: float
    skew_px: float = 0.0

    def __post_init__(self):
        _positive(self, "fx_px", "fy_px", "width_px", "height_px", "period_s")

    def intrinsics(self) -> Intrinsics:
        return Intrinsics(self.fx_px, self.fy_px, self.cx_px, self.cy_px,
                          self.width_px, self.height_px, self.skew_px)


@dataclass(frozen=True)
class Pose:
    """A rigid pose X_AB: translation_m = p_AB (metres), thetau_rad = theta*u of R_AB."""

    translation_m: Vec3
    thetau_rad: Vec3

    def __post_init__(self):
        if np.linalg.norm(self.thetau_rad) > np.pi + 1e-9:
            raise FieldError("thetau_rad", "theta = |thetau_rad| must be <= pi")

    def R(self) -> np.ndarray:
        return rotation_from_thetau(self.thetau_rad)

    def p(self) -> np.ndarray:
        return np.asarray(self.translation_m, dtype=float)

    def X(self) -> np.ndarray:
        """The (4, 4) homogeneous transform."""
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = self.R(), self.p()
        return X

    @classmethod
    def from_matrix(cls, X) -> Pose:
        X = np.asarray(X, dtype=float)
        return cls(tuple(X[:3, 3].tolist()), tuple(thetau_from_rotation(X[:3, :3]).tolist()))


@dataclass(frozen=True)
class Poses:
    X_TD: Pose
    X_TC_initial: Pose


@dataclass(frozen=True)
class StallTest:
    """A stall: net displacement of Y below fraction * window_steps * eps over the window."""

    window_steps: int = 20
    fraction: float = 0.2

    def __post_init__(self):
        _positive(self, "window_steps", "fraction")


@dataclass(frozen=True)
class LocalMinimumEscape:
    """Escape (paper sec. 2): gamma and chi times gain_factor for `steps` steps, per attempt."""

    gain_factor: float = 10.0
    steps: int = 20
    max_attempts: int = 3

    def __post_init__(self):
        _positive(self, "gain_factor", "steps")
        if self.max_attempts < 0:
            raise FieldError("max_attempts", f"must be >= 0, got {self.max_attempts}")


@dataclass(frozen=True)
class PlannerConfig:
    """Path planning in Y = [t; theta*u] (METHOD sec. 5, 9). eps is the step in Y units.

    guarded_pairs: [mark_id, part_name] pairs whose occlusion distance is guarded.
    divergence_factor: the plan fails when |Y| > divergence_factor |Y_i|.
    """

    alpha_px: float
    xi_px: float
    l_px: float
    gamma: float
    chi: float
    eps: float
    max_steps: int
    divergence_factor: float
    guarded_pairs: tuple[tuple[int, str], ...]
    potentials: Literal["both", "visibility", "none"] = "both"
    stall: StallTest = StallTest()
    escape: LocalMinimumEscape = LocalMinimumEscape()
    max_halvings: int = 10

    def __post_init__(self):
        _positive(self, "alpha_px", "xi_px", "l_px", "gamma", "chi", "eps", "max_steps")
        if self.max_halvings < 0:
            raise FieldError("max_halvings", f"must be >= 0, got {self.max_halvings}")
        if not self.divergence_factor > 1:
            raise FieldError("divergence_factor", f"must be > 1, got {self.divergence_factor}")


@dataclass(frozen=True)
class ControlConfig:
    """IBVS control (METHOD sec. 7): gain, convergence test (RMS error held), timeout.

    law: "planned" tracks the planned trajectory (sec. 5); "ibvs-current", "ibvs-desired",
    "ibvs-mean" are classic IBVS to s* with L at the current features, the desired ones or
    their mean (the baselines). A run has diverged when the camera is farther from the
    target's origin than divergence_factor times its initial distance.
    """

    lambda_per_s: float
    converged_error_px: float
    converged_hold_s: float
    timeout_s: float
    law: Literal["planned", "ibvs-current", "ibvs-desired", "ibvs-mean"] = "planned"
    divergence_factor: float = 3.0

    def __post_init__(self):
        _positive(self, "lambda_per_s", "converged_error_px", "timeout_s")
        if not self.divergence_factor > 1:
            raise FieldError("divergence_factor", f"must be > 1, got {self.divergence_factor}")
        if self.converged_hold_s < 0:
            raise FieldError("converged_hold_s", f"must be >= 0, got {self.converged_hold_s}")


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs. d_star_estimate_m is the rough d* given to the method."""

    name: str
    target: Target
    camera: CameraConfig
    poses: Poses
    d_star_estimate_m: float
    planner: PlannerConfig
    control: ControlConfig
    noise_px: float = 0.0
    noise_seed: int = 0
    description: str = ""

    def __post_init__(self):
        _positive(self, "d_star_estimate_m")
        if self.noise_px < 0:
            raise FieldError("noise_px", f"must be >= 0, got {self.noise_px}")
        cam, half = self.camera, min(self.camera.width_px, self.camera.height_px) / 2
        if self.planner.alpha_px >= half:
            raise FieldError(("planner", "alpha_px"), f"must be < half the image ({half} px)")
        ids, parts = self.mark_ids(), self.part_names()
        for k, (mark_id, part) in enumerate(self.planner.guarded_pairs):
            where = ("planner", "guarded_pairs", k)
            if mark_id not in ids:
                raise FieldError(where, f"unknown mark id {mark_id}")
            if part not in parts:
                raise FieldError(where, f"unknown part {part!r}")
            if self.mark_part_index()[ids.index(mark_id)] == parts.index(part):
                raise FieldError(where, f"mark {mark_id} belongs to part {part!r}")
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
        """Guarded pairs as 0-based (mark_index, part_index)."""
        ids, parts = self.mark_ids(), self.part_names()
        return [(ids.index(m), parts.index(p)) for m, p in self.planner.guarded_pairs]

    def plates(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per part, (plate vertices (m, 3) in T, unit outward normal (3,) in T)."""
        return [(part.plate_vertices(), part.normal()) for part in self.target.parts]

    # --- poses and images ---
    def X_TD(self) -> np.ndarray:
        return self.poses.X_TD.X()

    def X_TC_initial(self) -> np.ndarray:
        return self.poses.X_TC_initial.X()

    def X_DC_initial(self) -> np.ndarray:
        """Initial camera pose in D (4, 4): R_DC, p_DC of METHOD sec. 4."""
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
        path = Path(name_or_path)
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
