"""Target presets: a scenario's target written in a few lines (docs/targets.md).

``target: {preset: NAME, ...}`` in a scenario file is read by the preset class of that name,
whose ``resolve()`` builds the explicit :class:`~.types.Target` (checked as any target; a
scenario is written back with the explicit target, which loads to the same scenario):

- ``planar_grid`` (:class:`PlanarGrid`): rows x columns marks on one plate;
- ``box`` (:class:`Box`): the visible faces of a box, a grid of marks on each;
- ``paper`` (:class:`PaperTarget`): the paper's three-plane target, as in paper.yaml.

Conventions (paper.yaml's): a part's normal_T is its outward normal, toward the cameras;
plate vertices are counter-clockwise about it; the planar presets face -z_T (T's -z points
toward the cameras, T's origin at the centre of the marks), mark ids are 1..n row by row.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Literal

import numpy as np

from ..core.raycast import plate_around_points
from .typed_yaml import FieldError, from_data, read_yaml, short
from .types import Mark, Part, Target

MAX_GRID_SIDE = 20  # rows, columns of a grid: at most 400 marks a face
MAX_SIZE_M = 10.0  # spacing_m, margin_m, a box's sides


def _check_grid(obj) -> None:
    """rows, columns in [2, MAX_GRID_SIDE]; spacing_m > 0 (and <= MAX_SIZE_M)."""
    for name in ("rows", "columns"):
        value = getattr(obj, name)
        if not 2 <= value <= MAX_GRID_SIDE:
            raise FieldError(name, f"must be in [2, {MAX_GRID_SIDE}] (a grid of one row is a "
                             f"line of marks, no homography), got {value}")
    for name in ("spacing_m", "mark_radius_m"):
        value = getattr(obj, name)
        if not 0 < value <= MAX_SIZE_M:
            raise FieldError(name, f"must be in (0, {MAX_SIZE_M:g}] m, got {value}")
    if obj.spacing_m < 2 * obj.mark_radius_m:
        raise FieldError("spacing_m", f"must be >= a mark's diameter (2 mark_radius_m = "
                         f"{2 * obj.mark_radius_m:g} m): the disks would overlap, got "
                         f"{obj.spacing_m:g}")


def grid_points(rows: int, columns: int, spacing_m: float) -> np.ndarray:
    """(rows * columns, 2) in-plane coordinates (a, b) of a grid centred on 0, row by row:
    column c at a = (c - (columns - 1) / 2) spacing_m, row r at b = (r - (rows - 1) / 2)
    spacing_m."""
    b, a = np.mgrid[0:rows, 0:columns].reshape(2, -1).astype(float)
    return np.column_stack([a - (columns - 1) / 2, b - (rows - 1) / 2]) * spacing_m


def _marks(p_TM: np.ndarray, first_id: int) -> tuple[Mark, ...]:
    return tuple(Mark(first_id + k, tuple(p.tolist())) for k, p in enumerate(p_TM))


def _counter_clockwise(vertices: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The polygon's vertices (m, 3), reversed if needed to turn counter-clockwise about
    normal."""
    turn = np.cross(vertices[1] - vertices[0], vertices[2] - vertices[1]) @ normal
    return vertices if turn > 0 else vertices[::-1]


@dataclass(frozen=True)
class PlanarGrid:
    """``{preset: planar_grid}``: one plate, a grid of rows x columns marks spacing_m apart.

    T: origin at the grid's centre, the plate in the plane z = 0 facing -z_T (normal_T =
    (0, 0, -1)), columns along +x_T, rows along +y_T; mark ids 1..rows*columns row by row
    from (-x, -y), so that a camera on -z_T looking at the origin (a look-at with the
    default up) sees mark 1 at the image's top left. The plate is the marks' hull grown
    by margin_m (>= mark_radius_m, so every disk is on the plate) in the plane. Parameters:
    rows, columns (in [2, 20]), spacing_m (m, >= 2 mark_radius_m), mark_radius_m (m,
    default 5 mm), margin_m (m, default 20 mm), part (the plate's name, the reference part,
    default "plate"), coplanarity_tol_m (m, default 1 mm).
    """

    preset: Literal["planar_grid"]
    rows: int
    columns: int
    spacing_m: float
    mark_radius_m: float = 0.005
    margin_m: float = 0.02
    part: str = "plate"
    coplanarity_tol_m: float = 1e-3

    def __post_init__(self):
        _check_grid(self)
        if not self.mark_radius_m <= self.margin_m <= MAX_SIZE_M:
            raise FieldError("margin_m", f"must be in [mark_radius_m, {MAX_SIZE_M:g}] m (a "
                             f"mark's disk on the plate), got {self.margin_m}")

    def resolve(self) -> Target:
        ab = grid_points(self.rows, self.columns, self.spacing_m)
        p_TM = np.column_stack([ab, np.zeros(len(ab))])
        normal = np.array([0.0, 0.0, -1.0])
        plate = plate_around_points(self.part, p_TM, normal, self.margin_m)
        vertices = _counter_clockwise(np.array(plate.vertices), normal)
        vertices[:, 2] = 0.0  # the fit's round-off: the plate is the plane z = 0
        part = Part(self.part, tuple(normal.tolist()), _marks(p_TM, 1),
                    tuple(tuple(v) for v in vertices.tolist()))
        return Target((part,), self.part, self.mark_radius_m, self.coplanarity_tol_m)


#: The faces of a box: outward normal n, in-plane axes (e1: columns, e2: rows), the
#: centre in units of the half sizes (w/2, h/2, d/2) along x, y, z.
BOX_FACES = {
    "front": ((0, 0, -1), (1, 0, 0), (0, 1, 0), (0, 0, 0)),
    "left": ((-1, 0, 0), (0, 0, 1), (0, 1, 0), (-1, 0, 1)),
    "right": ((1, 0, 0), (0, 0, 1), (0, 1, 0), (1, 0, 1)),
    "top": ((0, -1, 0), (1, 0, 0), (0, 0, 1), (0, -1, 1)),
    "bottom": ((0, 1, 0), (1, 0, 0), (0, 0, 1), (0, 1, 1)),
}
BoxFace = Literal["front", "left", "right", "top", "bottom"]


@dataclass(frozen=True)
class Box:
    """``{preset: box}``: the visible faces of a box of size_m = (w, h, d) metres, a grid of
    rows x columns marks spacing_m apart centred on each face; each face is a plate, the
    whole face.

    T: origin at the centre of the front face, which faces -z_T (toward the cameras); the
    box spans x in [-w/2, w/2], y in [-h/2, h/2], z in [0, d]. Faces (outward normals):
    front -z_T, left -x_T, right +x_T, top -y_T (up in the image of a camera on -z_T with
    the default look-at up), bottom +y_T. On the front, top and bottom faces the grid's
    columns run along +x_T; on left and right along +z_T; rows along the face's other axis
    (+y_T, or +z_T on top and bottom). faces: the faces present, in the order of the mark
    ids (1.. face by face, row by row; default front, left, top: a camera can see them
    together from the front-left-top); reference_part: the face carrying the reference
    plane (default front). mark_radius_m (default 5 mm), coplanarity_tol_m (default 1 mm).
    Each face must hold its grid with mark_radius_m to spare at every edge.
    """

    preset: Literal["box"]
    size_m: tuple[float, float, float]
    rows: int = 2
    columns: int = 2
    spacing_m: float = 0.05
    faces: tuple[BoxFace, ...] = ("front", "left", "top")
    reference_part: str = "front"
    mark_radius_m: float = 0.005
    coplanarity_tol_m: float = 1e-3

    def __post_init__(self):
        _check_grid(self)
        for k, side in enumerate(self.size_m):
            if not 0 < side <= MAX_SIZE_M:
                raise FieldError(("size_m", k), f"must be in (0, {MAX_SIZE_M:g}] m, got {side}")
        if not self.faces:
            raise FieldError("faces", "needs at least one face")
        for k, face in enumerate(self.faces):
            if face in self.faces[:k]:
                raise FieldError(("faces", k), f"repeats face {face!r}")
        if self.reference_part not in self.faces:
            raise FieldError("reference_part", f"must be one of the faces {list(self.faces)}, "
                             f"got {short(self.reference_part)}")
        for k, face in enumerate(self.faces):
            width, height = self._face_size(face)
            need = (np.array([self.columns, self.rows]) - 1) * self.spacing_m \
                + 2 * self.mark_radius_m
            if need[0] > width or need[1] > height:
                raise FieldError(("faces", k), f"the {self.rows} x {self.columns} grid of marks "
                                 f"({need[1]:.4g} x {need[0]:.4g} m with the disks) does not fit "
                                 f"on the {face} face ({height:.4g} x {width:.4g} m)")

    def _face_size(self, face: str) -> tuple[float, float]:
        """(size along e1, size along e2) of a face, metres."""
        _, e1, e2, _ = BOX_FACES[face]
        return float(np.abs(e1) @ self.size_m), float(np.abs(e2) @ self.size_m)

    def resolve(self) -> Target:
        half = np.asarray(self.size_m, dtype=float) / 2
        parts, first_id = [], 1
        for face in self.faces:
            normal, e1, e2, centre = (np.asarray(v, dtype=float) for v in BOX_FACES[face])
            c, (width, height) = centre * half, self._face_size(face)
            ab = grid_points(self.rows, self.columns, self.spacing_m)
            p_TM = c + ab[:, :1] * e1 + ab[:, 1:] * e2
            corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [width / 2, height / 2]
            vertices = _counter_clockwise(c + corners[:, :1] * e1 + corners[:, 1:] * e2, normal)
            parts.append(Part(face, tuple(normal.tolist()), _marks(p_TM, first_id),
                              tuple(tuple(v) for v in vertices.tolist())))
            first_id += len(p_TM)
        return Target(tuple(parts), self.reference_part, self.mark_radius_m,
                      self.coplanarity_tol_m)


@dataclass(frozen=True)
class PaperTarget:
    """``{preset: paper}``: the paper's target (sec. 6: 11 marks on three planes P1, P2, P3,
    reference P1), the ``target`` section of the built-in paper.yaml (its header gives the
    frame T and the geometry). No parameters."""

    preset: Literal["paper"]

    def resolve(self) -> Target:
        path = resources.files("ivs_drake.scenario") / "builtin" / "paper.yaml"
        return from_data(Target, read_yaml(path, "paper.yaml")["target"], "paper.yaml")


PRESETS = {"planar_grid": PlanarGrid, "box": Box, "paper": PaperTarget}


def preset_form(name) -> type:
    """The preset class named ``name``; FieldError at ``preset`` for an unknown one."""
    if not isinstance(name, str) or name not in PRESETS:
        raise FieldError("preset", f"must be one of {', '.join(map(repr, PRESETS))}, got "
                         f"{short(name)}")
    return PRESETS[name]


__all__ = ["BOX_FACES", "PRESETS", "Box", "PaperTarget", "PlanarGrid", "grid_points",
           "preset_form"]
