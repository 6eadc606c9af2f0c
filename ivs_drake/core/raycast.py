"""Ground-truth visibility of point marks on planar plates, by ray casting in 3D.

Used by the simulator and the tests to say whether a mark is really hidden (paper sec.
3.5.2, the prototype case of docs/method.md sec. 8); the planner never sees it, it works on
the image only (:mod:`ivs_drake.core.potentials`). All positions are in one frame F, in
metres.

A part of the object is a :class:`Plate`: a planar convex polygon with a front face, the
one carrying the marks. A mark is hidden when the open segment from the camera centre to
the mark crosses another plate, or when the camera sees its own plate from behind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import as_finite_array, as_points
from .polygon import hull_of_list


def _plane_fit(points: np.ndarray):
    """Centroid (3,), unit normal (3,) and in-plane axis (3,) of the best-fit plane."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    return centroid, vt[2], vt[0]


@dataclass(frozen=True, eq=False)
class Plate:
    """A planar convex polygon in frame F, with a front face.

    Attributes:
        name: label, e.g. "P1".
        vertices: (m, 3) corners in F (metres), m >= 3, in any order: they are stored
            reordered counter-clockwise seen from the front (right-handed about ``normal``).
            They must be in strictly convex position (no corner inside the hull of the
            others, none on an edge, no duplicates).
        normal: (3,) outward normal of the front face (the face carrying the marks); any
            length > 0. It is stored as the unit normal of the best-fit plane of the
            vertices, oriented like the given one.
        planarity_tol_m: largest distance allowed from a vertex to the best-fit plane.
        normal_tol_rad: largest angle allowed between ``normal`` and the plane's normal.

    Raises ValueError when the vertices are not planar or not convex, or when the normal
    is zero or not perpendicular to the plane.
    """

    name: str
    vertices: np.ndarray
    normal: np.ndarray
    planarity_tol_m: float = 1e-6
    normal_tol_rad: float = 1e-3

    def __post_init__(self):
        vertices = as_points(self.vertices, "Plate.vertices", dim=3, min_count=3)
        normal = as_finite_array(self.normal, "Plate.normal", (3,))
        if np.linalg.norm(normal) == 0:
            raise ValueError(f"Plate {self.name!r}: normal must be non-zero")
        centroid, fit_normal, axis_1 = _plane_fit(vertices)
        off_plane = np.abs((vertices - centroid) @ fit_normal).max()
        if off_plane > self.planarity_tol_m:
            raise ValueError(
                f"Plate {self.name!r}: vertices are not planar ({off_plane:.3g} m off their "
                f"plane > planarity_tol_m = {self.planarity_tol_m:.3g})"
            )
        cosine = fit_normal @ normal / np.linalg.norm(normal)
        if np.arccos(min(abs(cosine), 1.0)) > self.normal_tol_rad:
            raise ValueError(f"Plate {self.name!r}: normal is not perpendicular to the plate")
        fit_normal = fit_normal if cosine > 0 else -fit_normal
        axis_2 = np.cross(fit_normal, axis_1)
        in_plane = (vertices - centroid) @ np.column_stack([axis_1, axis_2])
        hull = hull_of_list(in_plane.tolist())
        if len(hull) != vertices.shape[0]:
            raise ValueError(
                f"Plate {self.name!r}: vertices are not in strictly convex position "
                f"({vertices.shape[0] - len(hull)} inside, on an edge or duplicated)"
            )
        ordered = vertices[hull]
        ordered.flags.writeable = False
        fit_normal.flags.writeable = False
        object.__setattr__(self, "vertices", ordered)
        object.__setattr__(self, "normal", fit_normal)

    @property
    def offset(self) -> float:
        """The plate's plane is normal . x = offset (metres)."""
        return float(self.normal @ self.vertices.mean(axis=0))

    @property
    def inward_edge_normals(self) -> np.ndarray:
        """(m, 3) unit in-plane normals of the edges v_i -> v_{i+1}, pointing inside."""
        edges = np.roll(self.vertices, -1, axis=0) - self.vertices
        inward = np.cross(self.normal, edges)
        return inward / np.linalg.norm(inward, axis=1, keepdims=True)


def plate_around_points(name: str, p_FP, normal, grow_m: float, planarity_tol_m: float = 1e-4):
    """The plate made of the convex hull of points p_FP (k, 3), grown by grow_m in its plane.

    The points (e.g. the marks of one part) are projected on their best-fit plane; each
    edge of their hull is moved outward by grow_m (>= 0) and consecutive edges are
    intersected, so every point of the hull is at least grow_m inside the plate.
    ``normal`` (3,) chooses the front face: any vector on its side, e.g. from the points
    toward a camera that sees them (the plate's normal is that of the fitted plane).
    planarity_tol_m is the largest distance allowed from a point to the fitted plane.
    """
    p_FP = as_points(p_FP, "p_FP", dim=3, min_count=3)
    normal = as_finite_array(normal, "normal", (3,))
    grow_m = float(grow_m)
    if not np.isfinite(grow_m) or grow_m < 0:
        raise ValueError(f"grow_m must be finite and >= 0, got {grow_m}")
    centroid, fit_normal, axis_1 = _plane_fit(p_FP)
    off_plane = np.abs((p_FP - centroid) @ fit_normal).max()
    if off_plane > planarity_tol_m:
        raise ValueError(f"p_FP: points are {off_plane:.3g} m off their plane (> tolerance)")
    side = fit_normal @ normal
    if abs(side) <= 1e-9 * np.linalg.norm(normal) or not np.any(normal):
        raise ValueError("normal must point to one side of the points' plane (not lie in it)")
    if side < 0:
        fit_normal = -fit_normal
    axes = np.column_stack([axis_1, np.cross(fit_normal, axis_1)])
    in_plane = (p_FP - centroid) @ axes
    corners = in_plane[hull_of_list(in_plane.tolist())]
    if corners.shape[0] < 3:
        raise ValueError("p_FP: the points are collinear, they span no plate")
    edges = np.roll(corners, -1, axis=0) - corners
    outward = np.column_stack([edges[:, 1], -edges[:, 0]])
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    levels = np.einsum("ij,ij->i", outward, corners) + grow_m
    grown = [
        np.linalg.solve(np.stack([outward[i - 1], outward[i]]), [levels[i - 1], levels[i]])
        for i in range(corners.shape[0])
    ]
    vertices = centroid + np.asarray(grown) @ axes.T
    return Plate(name, vertices, fit_normal)


#: The default tolerance of :func:`hidden_marks` along the segment (metres).
EPS_M = 1e-6


def hidden_marks(p_FC, p_FM, mark_plate, plates, eps_m: float = EPS_M):
    """Which marks the camera centre cannot see, by ray casting (ground truth).

    Mark i is hidden when
    - back face: the camera is on or behind the front face of the mark's own plate,
      normal . (p_FC - p_FM[i]) <= 0; hidden_by[i] = its own plate (this takes precedence);
    - occlusion: the segment from p_FC to p_FM[i] crosses another plate's polygon (closed:
      a ray through an edge counts) at a point more than eps_m from both end points;
      hidden_by[i] = the crossed plate nearest to the camera. A segment lying in a plate's
      plane does not cross it.

    Args:
        p_FC: (3,) camera centre in F.
        p_FM: (n, 3) mark centres in F.
        mark_plate: (n,) index in ``plates`` of the plate each mark lies on (-1: none, no
            back-face test).
        plates: sequence of :class:`Plate` in F.
        eps_m: tolerance (>= 0) along the segment, so that a mark lying on a plate's
            edge, or a camera touching a plate, does not count as a crossing.

    Returns:
        hidden (n,) bool and hidden_by (n,) int (-1 when visible).

    For many camera positions and the same marks and plates, build a :class:`RayCaster`
    once and call its :meth:`~RayCaster.hidden`.
    """
    p_FC = as_finite_array(p_FC, "p_FC", (3,))
    return RayCaster(p_FM, mark_plate, plates, eps_m).hidden(p_FC)


class RayCaster:
    """:func:`hidden_marks` for fixed marks and plates (frame F) and a moving camera: all
    that does not depend on the camera is validated and computed once, and
    :meth:`hidden` tests every mark against every plate at once (the true camera calls it
    at every video frame). Where the end-point tolerance cannot matter (the camera and
    every mark more than 2 eps_m off the planes they could cross: almost every frame), the
    test is one product with the fixed planes that bound each plate's shadow
    (:class:`_Shadows`); elsewhere the crossing points are computed (:meth:`_polygon_hits`).

    Args:
        p_FM, mark_plate, plates, eps_m: as in :func:`hidden_marks` (ValueError when bad).
    """

    def __init__(self, p_FM, mark_plate, plates, eps_m: float = EPS_M):
        self.p_FM = as_points(p_FM, "p_FM", dim=3)
        n, P = self.p_FM.shape[0], len(plates)
        mark_plate = as_finite_array(mark_plate, "mark_plate", (n,))
        if np.any(mark_plate != np.round(mark_plate)) or np.any(mark_plate < -1) or np.any(
            mark_plate >= P
        ):
            raise ValueError(f"mark_plate must hold plate indices in [-1, {P})")
        self.mark_plate = mark_plate.astype(np.intp)
        if not all(isinstance(plate, Plate) for plate in plates):
            raise ValueError("plates must be a sequence of Plate")
        self.eps_m = float(eps_m)
        if not np.isfinite(self.eps_m) or self.eps_m < 0:
            raise ValueError(f"eps_m must be finite and >= 0, got {eps_m}")
        # The plates stacked: unit normals (P, 3), planes normal . x = offset (P,), corners
        # and inward edge normals (P, m, 3), m the largest corner count; a plate with fewer
        # corners repeats its last corner and edge (the same half-plane test twice).
        m = max((len(plate.vertices) for plate in plates), default=3)

        def padded(rows):
            return np.concatenate([rows, np.repeat(rows[-1:], m - len(rows), axis=0)])

        self.normals = np.array([plate.normal for plate in plates]).reshape(P, 3)
        self.offsets = np.array([plate.offset for plate in plates])
        self.corners = np.array([padded(plate.vertices) for plate in plates]).reshape(P, m, 3)
        self.inward = np.array([padded(plate.inward_edge_normals)
                                for plate in plates]).reshape(P, m, 3)
        # Signed distances (n, P) of the marks to the planes, and which plates may hide
        # which mark (not its own).
        self._s_M = self.p_FM @ self.normals.T - self.offsets
        self._others = self.mark_plate[:, None] != np.arange(P)
        self._own = self.mark_plate >= 0
        self._own_normal = self.normals[self.mark_plate] if P else np.zeros((n, 3))
        # The edge tests of _polygon_hits, split into what moves with the camera and what does
        # not: (x - corner) . inward for x on a segment, with the edges' levels
        # corner . inward (P, m) and the marks' p_FM . inward (n, P, m) computed here.
        self._levels = np.einsum("pmj,pmj->pm", self.corners, self.inward)
        self._G = np.einsum("nj,pmj->npm", self.p_FM, self.inward)
        # The tolerance eps_m along a segment matters only near its ends: a crossing point
        # is at least |s_C| from the camera and |s_M| from the mark (a segment is never
        # shorter than its extent along a plane's normal). Where every mark is more than
        # twice eps_m off the other plates' planes, the test at the marks' end never fails,
        # and at a camera as far from every plane the shadows decide alone (hidden).
        off_planes = np.abs(self._s_M[self._others])
        marks_clear = bool(off_planes.size == 0 or off_planes.min() > 2.0 * self.eps_m)
        self._shadows = _Shadows(self.p_FM, self.normals, self.offsets, self.corners,
                                 self._s_M, self._others) if marks_clear else None

    def hidden(self, p_FC, segment=None) -> tuple[np.ndarray, np.ndarray]:
        """(hidden (n,) bool, hidden_by (n,) int) seen from the camera centre p_FC (3,), a
        finite array (unchecked): :func:`hidden_marks` validates it. ``segment`` (n, 3),
        if given, is p_FM - p_FC (the caller's, computed once)."""
        segment = self.p_FM - p_FC if segment is None else segment
        s_C = self.normals @ p_FC - self.offsets  # (P,) the camera's signed distances
        if self._shadows is not None and min(map(abs, s_C.tolist()), default=np.inf) > \
                2.0 * self.eps_m:  # the tolerance eps_m cannot matter: the shadows decide
            hits = self._shadows.contain(p_FC)
        else:
            hits = self._polygon_hits(p_FC, segment, s_C)
        hidden_by = (self._nearest(hits, s_C) if hits.any()
                     else np.full(segment.shape[0], -1, dtype=np.intp))
        # Back face: normal . (p_FC - p_FM) <= 0, i.e. normal . segment >= 0.
        back = self._own & (np.einsum("ij,ij->i", segment, self._own_normal) >= 0.0)
        hidden_by[back] = self.mark_plate[back]
        return hidden_by >= 0, hidden_by

    def _nearest(self, hits, s_C) -> np.ndarray:
        """hidden_by (n,) from the plates that hide each mark, hits (n, P): of several, the
        one the segment meets first from the camera (the smallest lam = s_C / (s_C - s_M),
        the first of equals, as a loop over the plates would choose); -1 where none."""
        lam = np.divide(s_C, s_C - self._s_M, out=np.full(hits.shape, np.inf), where=hits)
        nearest = lam.argmin(axis=1)
        nearest[~hits.any(axis=1)] = -1
        return nearest

    def _polygon_hits(self, p_FC, segment, s_C) -> np.ndarray:
        """(n, P) bool: the segment from the camera to mark i crosses plate p's polygon at
        a point more than eps_m from both of its ends, by the crossing points (the general
        test, used near the planes where the shadows of :class:`_Shadows` do not apply).

        The segment to mark i meets plate p's plane at x = p_FC + lam (p_FM_i - p_FC),
        lam = s_C / (s_C - s_M); x is in the polygon when (x - c_pk) . e_pk >= 0 for every
        corner c_pk and inward edge normal e_pk, i.e. when
        (p_FC . e_pk - c_pk . e_pk) + lam (p_FM_i . e_pk - p_FC . e_pk) >= 0: per frame,
        only the products p_FC . e_pk are new.
        """
        crossing = (s_C * self._s_M < 0) & self._others
        if not crossing.any():
            return crossing
        lam = s_C / np.where(crossing, s_C - self._s_M, 1.0)  # where it meets the plane
        length = np.sqrt(np.einsum("ij,ij->i", segment, segment))[:, None]
        crossing &= (lam * length > self.eps_m) & ((1.0 - lam) * length > self.eps_m)
        camera = self.inward @ p_FC  # (P, m)
        edge = (camera - self._levels) + lam[..., None] * (self._G - camera)  # (n, P, m)
        return crossing & (edge >= 0.0).all(axis=2)


class _Shadows:
    """The shadow of each plate cast from each mark, for :class:`RayCaster`: the region
    where a camera cannot see mark i past plate p.

    The segment from a camera C to mark M_i crosses plate p's polygon exactly when C is
    beyond the plate's plane (on the side away from M_i) and inside the cone with apex M_i
    through the polygon. The cone is the intersection of the half-spaces through M_i and
    each edge (c_k, c_k+1): N_ik . (C - M_i) >= 0 with N_ik = (c_k - M_i) x (c_k+1 - M_i),
    oriented toward the polygon. Every plane is fixed, so a camera position is tested
    against all of them (n marks x P plates x (1 + m) planes) in one product. This holds
    where the segment's end-point tolerance eps_m cannot matter: the caller uses it only
    when every mark and the camera are more than 2 eps_m off the planes they could cross
    (the tolerance is tested along the segment, never shorter than across a plane).

    A plate padded with repeated corners (RayCaster) has zero planes there: 0 >= 0 holds.
    A mark's own plate never hides it (its far-side plane is -inf): the back-face test is
    the caller's.
    """

    def __init__(self, p_FM, normals, offsets, corners, s_M, others):
        n, (P, m, _) = p_FM.shape[0], corners.shape
        to_corner = corners[None] - p_FM[:, None, None]  # (n, P, m, 3): c_pk - M_i
        sides = np.cross(to_corner, np.roll(to_corner, -1, axis=2))
        inside = corners.mean(axis=1)[None, :, None] - p_FM[:, None, None]  # toward the plate
        sides *= np.sign(np.einsum("npmj,npmj->npm", sides, inside))[..., None]
        side_levels = -np.einsum("npmj,nj->npm", sides, p_FM)
        # Beyond the plane: -sign(s_M) (normal . C - offset) >= 0 (> 0 where it is used).
        away = -np.sign(s_M)  # (n, P)
        far = away[..., None] * normals[None]  # (n, P, 3)
        far_levels = np.where(others, away * -offsets[None], -np.inf)
        self._A = np.concatenate([far[:, :, None], sides], axis=2).reshape(-1, 3)
        self._b = np.concatenate([far_levels[..., None], side_levels], axis=2).reshape(-1)
        self._shape = (n, P, m + 1)

    def contain(self, p_FC) -> np.ndarray:
        """(n, P) bool: the camera centre p_FC (3,) in the shadow of plate p from mark i."""
        return ((self._A @ p_FC + self._b).reshape(self._shape) >= 0.0).all(axis=2)
