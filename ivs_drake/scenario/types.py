"""The data types of a scenario's target, camera and poses (see :mod:`ivs_drake.scenario`).

Frames: T is the target frame; a :class:`Pose` X_AB holds p_AB (metres) and the theta*u
vector of R_AB (radians), or is written as a :class:`LookAt`. A target may be written as a
preset (:mod:`.presets`). Values are checked on construction (FieldError names the field).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..core._checks import in_range, interval_text
from ..core.camera import Intrinsics
from ..core.pose import look_at
from ..core.rotation import rotation_from_thetau, thetau_from_rotation
from .typed_yaml import FieldError, short

Vec3 = tuple[float, float, float]

MAX_IMAGE_PX = 4096  # largest image width and height (a 4K sensor; a rendered frame's buffers)
PERIOD_RANGE_S = (1e-3, 1.0)  # video period: 1 kHz to 1 Hz
FIELD_OF_VIEW_RANGE_DEG = (1.0, 170.0)  # camera.fx_px, fy_px across the image
COLLINEAR_TOL = 5e-3  # reference marks within this fraction of their extent of a line: collinear
MAX_COPLANARITY_FRACTION = 0.05  # coplanarity_tol_m, of the target's size (its plates' extent)
MAX_NAME_CHARS = 64  # a scenario's and a part's name (in every message, in file names)


def check_positive(obj, *names: str) -> None:
    """FieldError "NAME: must be > 0, got VALUE" for the first of obj's fields ``names``
    that is not a finite number > 0 (:func:`ivs_drake.core._checks.in_range`)."""
    for name in names:
        if not in_range(getattr(obj, name), 0, low_open=True):
            raise FieldError(name, f"must be {interval_text(0, low_open=True)}, got "
                             f"{getattr(obj, name)}")


def check_name(obj, name: str) -> None:
    """FieldError unless obj's field ``name`` is a name a message can show as it is: not
    empty, at most MAX_NAME_CHARS characters, every one printable (no control character,
    no terminal escape sequence, no line break, no bidirectional override)."""
    value = getattr(obj, name)
    if not value.strip():
        raise FieldError(name, f"must not be empty, got {value!r}")
    if len(value) > MAX_NAME_CHARS:
        raise FieldError(name, f"must be at most {MAX_NAME_CHARS} characters, got "
                         f"{len(value)}: {short(value)}")
    if not value.isprintable():
        bad = next(c for c in value if not c.isprintable())
        raise FieldError(name, f"must hold printable characters only, got {short(value)} "
                         f"(the character {bad!r})")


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
        check_name(self, "name")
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
    """The object: its parts, the reference plane (docs/method.md sec. 4) and the mark radius.

    Every mark and plate vertex lies within ``coplanarity_tol_m`` of its part's plane
    (through the plate's centroid, normal ``normal_T``); every mark's disk lies inside
    its convex plate, whose outline is simple (no star); mark centres are at least a mark's
    diameter (2 mark_radius_m) apart, across parts too (closer disks overlap: one blob).
    coplanarity_tol_m is at most MAX_COPLANARITY_FRACTION (5 %) of the target's size, the
    diagonal of the box bounding every plate vertex (beyond it "in the plane" means nothing).
    The reference part carries what the homography needs (sec. 3.1,
    :func:`ivs_drake.core.homography.estimate_homography`): >= 4 marks with no 3 of them
    on a line (all of them when every mark is on it), or exactly 3 not on a line and >= 5
    marks off its plane. Written as a preset in YAML: ``{preset: planar_grid, ...}``
    (:mod:`.presets`, docs/targets.md).
    """

    parts: tuple[Part, ...]
    reference_part: str
    mark_radius_m: float
    coplanarity_tol_m: float = 1e-3

    @classmethod
    def yaml_form(cls, data: dict):
        """The preset that reads a ``{preset: NAME, ...}`` mapping (None: explicit parts)."""
        if "preset" not in data:
            return None
        from .presets import preset_form  # the presets build Targets
        return preset_form(data["preset"])

    def __post_init__(self):
        check_positive(self, "mark_radius_m", "coplanarity_tol_m")
        names = [part.name for part in self.parts]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise FieldError(("parts", i, "name"), f"duplicate part name {short(name)}")
        if self.reference_part not in names:
            raise FieldError(
                "reference_part", f"unknown part {short(self.reference_part)}; parts: "
                f"{short(names)}")
        seen = set()
        for i, part in enumerate(self.parts):
            for j, mark in enumerate(part.marks):
                if mark.id in seen:
                    raise FieldError(("parts", i, "marks", j, "id"), f"duplicate mark id {mark.id}")
                seen.add(mark.id)
        if seen != set(range(1, len(seen) + 1)):
            raise FieldError("parts", f"mark ids must be 1..{len(seen)} (the paper's numbering), "
                             f"got {sorted(seen)}")
        self._check_coplanarity_tol()
        for i, part in enumerate(self.parts):
            self._check_part(i, part)
        self._check_mark_spacing()
        self._check_reference_count(names.index(self.reference_part), len(seen))
        self._check_reference_marks(names.index(self.reference_part))

    def _check_coplanarity_tol(self) -> None:
        corners = np.concatenate([part.plate_vertices() for part in self.parts])
        size = float(np.linalg.norm(np.ptp(corners, axis=0)))
        if not self.coplanarity_tol_m <= MAX_COPLANARITY_FRACTION * size:
            raise FieldError("coplanarity_tol_m", f"must be <= {MAX_COPLANARITY_FRACTION:.0%} of "
                             f"the target's size ({size:.4g} m, its plates' extent), i.e. "
                             f"{MAX_COPLANARITY_FRACTION * size:.3g} m, got "
                             f"{self.coplanarity_tol_m:.4g}")

    def _check_mark_spacing(self) -> None:
        """Mark centres at least 2 mark_radius_m apart (closer disks overlap); the pair with
        the smallest ids is reported, at the mark of the larger id."""
        rows = [(mark.id, i, j) for i, part in enumerate(self.parts)
                for j, mark in enumerate(part.marks)]
        points = np.array([self.parts[i].marks[j].p_TM_m for _, i, j in rows], dtype=float)
        diameter = 2 * self.mark_radius_m
        close = [sorted((a, b), key=lambda k: rows[k][0])
                 for a, b in cKDTree(points).query_pairs(diameter)
                 if np.linalg.norm(points[a] - points[b]) < diameter]
        if close:
            a, b = min(close, key=lambda ab: (rows[ab[1]][0], rows[ab[0]][0]))
            distance = float(np.linalg.norm(points[a] - points[b]))
            raise FieldError(("parts", rows[b][1], "marks", rows[b][2], "p_TM_m"),
                             f"mark {rows[b][0]} is {distance * 1e3:.3g} mm from mark "
                             f"{rows[a][0]}: mark centres must be at least a mark's diameter "
                             f"({diameter * 1e3:.3g} mm) apart (their disks overlap)")

    def _check_reference_count(self, i: int, n_marks: int) -> None:
        """>= 4 reference marks, or 3 and >= 5 others (estimate_homography's two algorithms)."""
        part = self.parts[i]
        n_ref = len(part.marks)
        if n_ref >= 4 or (n_ref == 3 and n_marks - n_ref >= 5):
            return
        ids = sorted(mark.id for mark in part.marks)
        raise FieldError("reference_part", f"the reference plane {part.name} has {n_ref} "
                         f"mark{'s' if n_ref != 1 else ''} ({short(ids)}) and {n_marks - n_ref} "
                         "are off it: the homography needs >= 4 marks on it, or 3 and >= 5 "
                         "off it (sec. 3.1)")

    def _check_reference_marks(self, i: int) -> None:
        """The homography needs 4 reference marks with no 3 on a line (3 not on a line, with
        the linearized algorithm): refuse a line through all but at most one of them, within
        COLLINEAR_TOL of their extent (the triangle's longest side for 3 marks)."""
        part = self.parts[i]
        n, marks = part.normal(), np.array([m.p_TM_m for m in part.marks], dtype=float)
        q = (marks - marks.mean(axis=0)) @ _plane_basis(n).T
        extent = np.linalg.norm(np.ptp(q, axis=0))
        if len(q) == 3:
            extent = max(np.linalg.norm(q[a] - q[b]) for a, b in ((0, 1), (0, 2), (1, 2)))
        for a, b in ((0, 1), (0, 2), (1, 2)):
            e = q[b] - q[a]
            length = np.linalg.norm(e)
            if length == 0:
                continue
            off = np.abs(e[0] * (q[:, 1] - q[a, 1]) - e[1] * (q[:, 0] - q[a, 0])) / length
            on_line = np.flatnonzero(off <= COLLINEAR_TOL * extent)
            if len(on_line) >= max(len(q) - 1, 3):
                ids = [part.marks[j].id for j in on_line]
                raise FieldError(("parts", i, "marks"), f"marks {short(ids)} of the reference "
                                 f"plane {part.name} lie on a line: the homography needs 4 "
                                 "of its marks with no 3 on a line (sec. 3.1)")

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
        dots = np.sum(edges * after, axis=1)
        winding = abs(float(np.sum(np.arctan2(turns, dots)))) / (2 * math.pi)
        if winding > 1.5:  # a star polygon turns the same way at every vertex, several times
            raise FieldError(("parts", i, "plate_T_m"), "the plate outline intersects itself "
                             f"(it winds {winding:.0f} times around its centre, a star): give "
                             "the vertices of a convex polygon in order")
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
class PinholeCameraConfig:
    """The scenario's ``camera``: pinhole intrinsics of the vision model (core.camera
    convention) and the video period. Not pydrake's CameraConfig (a rendering sensor's
    description): :mod:`ivs_drake.drake.camera` builds Drake's CameraInfo from this.

    width_px, height_px: at most MAX_IMAGE_PX (4096) each; period_s: within PERIOD_RANGE_S
    (1 ms to 1 s); fx_px, fy_px: a field of view within FIELD_OF_VIEW_RANGE_DEG (1 to 170
    deg) across the image's width and height (fx = (width / 2) / tan(fov / 2)). The
    defaults are the paper's camera (sec. 6): 640 x 480 px, fx = fy = 800 px, the
    principal point at the image centre (320, 240) px, no skew, 25 Hz video.
    """

    fx_px: float = 800.0
    fy_px: float = 800.0
    cx_px: float = 320.0
    cy_px: float = 240.0
    width_px: int = 640
    height_px: int = 480
    period_s: float = 0.04
    skew_px: float = 0.0

    def __post_init__(self):
        check_positive(self, "fx_px", "fy_px", "width_px", "height_px", "period_s")
        for name in ("width_px", "height_px"):
            if getattr(self, name) > MAX_IMAGE_PX:
                raise FieldError(name, f"must be <= {MAX_IMAGE_PX} px, got {getattr(self, name)}")
        for name, size in (("fx_px", self.width_px), ("fy_px", self.height_px)):
            fov_deg = 2 * math.degrees(math.atan(0.5 * size / getattr(self, name)))
            low, high = FIELD_OF_VIEW_RANGE_DEG
            if not low <= fov_deg <= high:
                raise FieldError(name, f"gives a field of view of {fov_deg:.3g} deg across the "
                                 f"{size} px image; it must be in [{low:g}, {high:g}] deg "
                                 f"(got {getattr(self, name)})")
        low, high = PERIOD_RANGE_S
        if not low <= self.period_s <= high:
            raise FieldError("period_s", f"must be in [{low:g}, {high:g}] s, got {self.period_s}")

    def intrinsics(self) -> Intrinsics:
        return Intrinsics(self.fx_px, self.fy_px, self.cx_px, self.cy_px,
                          self.width_px, self.height_px, self.skew_px)


#: The former name of :class:`PinholeCameraConfig`, kept for the scripts that import it.
CameraConfig = PinholeCameraConfig


@dataclass(frozen=True)
class Pose:
    """A rigid pose X_AB: translation_m = p_AB (metres), thetau_rad = theta*u of R_AB.

    In YAML a camera pose may instead be written ``{look_at: {eye_m: [...], target_m:
    [...], roll_deg: r}}`` (:class:`LookAt`); it is written back in this explicit form.
    """

    translation_m: Vec3
    thetau_rad: Vec3

    @classmethod
    def yaml_form(cls, data: dict):
        """:class:`LookAtForm` for a ``{look_at: ...}`` mapping (None: the explicit form)."""
        return LookAtForm if "look_at" in data else None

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
class LookAt:
    """A camera pose X_AC written as a look-at (:func:`ivs_drake.core.pose.look_at`).

    eye_m: p_AC, the camera's origin (metres, in A: T for a scenario's poses). target_m: a
    point (metres, in A) on the optical axis +z, in front of the camera. up_A: the camera's +y
    (image down) is as close as possible to -up_A, so up_A is "up" in the image; the default
    (0, -1, 0) makes a camera looking along +z_A have the axes of A (the paper's D and T).
    roll_deg: then the camera turns by this (degrees, in [-360, 360]) about its optical
    axis, right-handed about +z: its x axis toward its y axis, the image turning the other
    way.
    """

    eye_m: Vec3
    target_m: Vec3
    roll_deg: float = 0.0
    up_A: Vec3 = (0.0, -1.0, 0.0)

    def __post_init__(self):
        z = np.subtract(self.target_m, self.eye_m, dtype=float)
        if not np.linalg.norm(z) > 1e-9:
            raise FieldError("target_m", f"must differ from eye_m, got {short(self.target_m)}")
        up = np.asarray(self.up_A, dtype=float)
        if not np.linalg.norm(up) > 0:
            raise FieldError("up_A", f"must not be zero, got {short(self.up_A)}")
        if np.linalg.norm(np.cross(up / np.linalg.norm(up), z / np.linalg.norm(z))) < 1e-6:
            raise FieldError("up_A", f"{short(self.up_A)} is parallel to the viewing direction "
                             "(target_m - eye_m): give another up")
        if not abs(self.roll_deg) <= 360:
            raise FieldError("roll_deg", f"must be in [-360, 360], got {self.roll_deg}")

    def X(self) -> np.ndarray:
        """X_AC (4, 4)."""
        return look_at(self.eye_m, self.target_m, self.up_A, math.radians(self.roll_deg))

    def pose(self) -> Pose:
        return Pose.from_matrix(self.X())


@dataclass(frozen=True)
class LookAtForm:
    """A pose written ``{look_at: {...}}`` in YAML (:class:`LookAt`)."""

    look_at: LookAt

    def resolve(self) -> Pose:
        return self.look_at.pose()


@dataclass(frozen=True)
class Poses:
    X_TD: Pose
    X_TC_initial: Pose
