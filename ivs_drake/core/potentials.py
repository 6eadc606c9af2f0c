"""Repulsive image potentials: visibility (eq. 18) and self-occlusion (eqs. 21-22).

docs/method.md sec. 5 and 9.4-9.6. All distances are in pixels; the gradients are with respect
to the pixel coordinates uv (n, 2) of the marks. Both potentials are built on one barrier

    phi(delta; margin) = 0                                          delta >= margin
                       = -(1 - delta/margin)^2 log(delta/margin)    0 < delta < margin
                       = +inf                                       delta <= 0

which is continuous and differentiable (C1, in fact C2) at delta = margin, and unbounded as
delta -> 0+. Outside its domain (some distance <= 0) a potential is +inf and its gradient
is NaN everywhere: the planner must refuse such configurations (halve its step, docs/method.md
sec. 9.4) rather than use the value.

Cost: these run at every planning step, so the small cases run in plain Python where numpy's
per-call overhead would dominate. Measured for the paper's 11 marks and 7 guarded pairs
against one 4-mark part (shared 2-core machine): occlusion_potential 0.10 ms (0.14 ms with
the barrier active), 0.08 / 0.11 ms through a prebuilt :class:`GuardedPairs`, which skips
re-validating the indices; visibility_potential 0.06 ms.
"""

from __future__ import annotations

import operator

import numpy as np

from ._checks import as_finite_array, as_points, check_positive_scalar
from .camera import border_margin_unchecked
from .polygon import hull_edges, hull_of_list, nearest_edges

# Distances of a point (u, v) to the borders u = 0, u = width, v = 0, v = height.
_BORDER_COLUMNS = np.array([0, 0, 1, 1])
_BORDER_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])
_BORDER_JACOBIAN = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def _barrier(delta: np.ndarray, margin: float):
    """Unchecked :func:`barrier` on an array ``delta`` (any shape), all delta > 0.

    Clipping r = delta / margin at 1 makes both formulas vanish beyond the margin.
    """
    r = np.minimum(delta * (1.0 / margin), 1.0)
    log_r = np.log(r)
    one_minus = 1.0 - r
    phi = one_minus * one_minus * (0.0 - log_r)  # +0.0, not -0.0, beyond the margin
    dphi = (2.0 * one_minus * log_r - one_minus * one_minus / r) * (1.0 / margin)
    return phi, dphi


def barrier(delta, margin):
    """The barrier phi(delta; margin) and its derivative d phi / d delta (see module doc).

    Args:
        delta: distance(s), any shape, finite (pixels).
        margin: influence distance (> 0, same unit): phi = 0 for delta >= margin.

    Returns:
        (phi, dphi_ddelta), arrays of delta's shape (floats for a scalar delta). For
        delta <= 0, phi = +inf and dphi_ddelta = NaN (undefined; the one-sided limit at
        0+ is -inf).

    >>> [round(float(v), 6) for v in barrier([50.0, 20.0], 40.0)[0]]
    [0.0, 0.173287]
    """
    margin = check_positive_scalar(margin, "margin")
    delta = as_finite_array(delta, "delta")
    delta_1d = np.atleast_1d(delta)
    outside = delta_1d <= 0.0
    phi, dphi = _barrier(np.where(outside, margin, delta_1d), margin)
    phi[outside] = np.inf
    dphi[outside] = np.nan
    if delta.ndim == 0:
        return float(phi[0]), float(dphi[0])
    return phi.reshape(delta.shape), dphi.reshape(delta.shape)


def visibility_potential(uv, width_px: float, height_px: float, alpha_px: float,
                         margin_px: float = 0.0):
    """Visibility potential V_fs(s) (eq. 18 as restated in docs/method.md sec. 5) and its gradient.

    V_fs = sum over the n points and the 4 borders of the image [0, width] x [0, height] of
    phi(delta - margin; alpha - margin), delta the point's distance to the border
    (:func:`border_distances`). V_fs = 0 when every point is at least alpha pixels inside
    the image (the set C); it is unbounded as a point comes within ``margin_px`` of a border
    (the border constraint's hard margin, ``planner.constraints.border_margin_px``, in the
    planner: docs/method.md sec. 10.1).

    Args:
        uv: (n, 2) pixel coordinates of the points.
        width_px, height_px: image size (> 0).
        alpha_px: influence margin (> margin_px).
        margin_px: the hard margin (>= 0): the barrier's infinite wall.

    Returns:
        (V, dV_duv): float and (n, 2). V = inf and dV_duv = NaN when a point is within
        margin_px of a border (on or outside it, for margin_px = 0).
    """
    uv = as_points(uv, "uv")
    width_px = check_positive_scalar(width_px, "width_px")
    height_px = check_positive_scalar(height_px, "height_px")
    margin_px = check_positive_scalar(margin_px, "margin_px", allow_zero=True)
    alpha_px = check_positive_scalar(alpha_px, "alpha_px")
    if not alpha_px > margin_px:
        raise ValueError(f"alpha_px must be > margin_px ({margin_px}), got {alpha_px}")
    return visibility_kernel(uv, width_px, height_px, alpha_px - margin_px, margin_px)


def border_distances(uv, width_px: float, height_px: float) -> np.ndarray:
    """Distances (n, 4) of each point of uv (n, 2) to the borders u = 0, u = width,
    v = 0, v = height (negative outside), unchecked: the one definition of a mark's
    distance to a border, measured from its centre (the extracted feature), that the
    visibility potential and the border constraint share."""
    return uv[:, _BORDER_COLUMNS] * _BORDER_SIGNS + (0.0, width_px, 0.0, height_px)


def border_margins(uv, width_px: float, height_px: float) -> np.ndarray:
    """Each point's distance (...,) to its nearest border: the minimum over the four
    of :func:`border_distances`, for points uv (..., 2) (any leading shape), unchecked."""
    return border_margin_unchecked(uv, width_px, height_px)


def visibility_kernel(uv, width_px: float, height_px: float, width_of_zone_px,
                      margin_px=0.0):
    """:func:`visibility_potential` unchecked: the sum of phi(delta - margin; zone) over the
    points and borders, with ``width_of_zone_px`` (> 0) and ``margin_px`` scalars or
    arrays broadcasting to (n, 4) (per point and per border, the order of
    :func:`border_distances`): the barrier's wall at margin_px, zero from margin_px +
    width_of_zone_px on."""
    distances = border_distances(uv, width_px, height_px) - margin_px
    if distances.min() <= 0.0:
        return np.inf, np.full_like(uv, np.nan)
    phi, dphi = _barrier(distances, width_of_zone_px)
    return float(phi.sum()), dphi @ _BORDER_JACOBIAN


def _as_index(value, size: int, name: str, position: int) -> int:
    """``value`` as an index in [0, size); the error names ``name.format(position)``."""
    try:
        index = operator.index(value)
    except TypeError as error:
        where = name.format(position)
        raise ValueError(f"{where} must be an integer index, got {value!r}") from error
    if not 0 <= index < size:
        raise ValueError(f"{name.format(position)} = {index} is out of range [0, {size})")
    return index


class GuardedPairs:
    """Validated guarded pairs (mark j, part P), for repeated evaluation in a planning loop.

    :func:`occlusion_distances` and :func:`occlusion_potential` build one per call; a
    planner can build it once and call :meth:`distances` / :meth:`potential`, which
    skips the validation of the indices (about 15 us a call).

    Args:
        guarded_pairs: sequence of (mark_index j, part_index P) pairs (docs/method.md sec. 9.6).
        part_points: sequence, per part, of the indices (>= 2) of the marks forming that part;
            the part's image is the convex hull of those marks' images.
        n_marks: number of marks n (rows of uv).
    """

    def __init__(self, guarded_pairs, part_points, n_marks: int):
        try:
            self.n_marks = operator.index(n_marks)
        except TypeError as error:
            raise ValueError(f"n_marks must be an integer, got {n_marks!r}") from error
        if self.n_marks < 0:
            raise ValueError(f"n_marks must be >= 0, got {self.n_marks}")
        by_part: dict[int, list[tuple[int, int]]] = {}
        for row, pair in enumerate(guarded_pairs):
            try:
                mark_value, part_value = pair
            except (TypeError, ValueError) as error:
                raise ValueError(
                    f"guarded_pairs[{row}] must be a (mark_index, part_index) pair, got {pair!r}"
                ) from error
            mark = _as_index(mark_value, self.n_marks, "guarded_pairs[{}] mark index", row)
            part = _as_index(part_value, len(part_points), "guarded_pairs[{}] part index", row)
            by_part.setdefault(part, []).append((row, mark))
        self.count = sum(len(members) for members in by_part.values())
        self._groups = []
        self._last: tuple = (None, None)  # (uv bytes, records) of the last evaluation
        for part, members in by_part.items():
            try:
                entries = list(part_points[part])
            except TypeError as error:
                raise ValueError(f"part_points[{part}] must be a sequence of mark indices") from (
                    error
                )
            where = f"part_points[{part}][{{}}]"
            part_marks = [_as_index(i, self.n_marks, where, k) for k, i in enumerate(entries)]
            if len(part_marks) < 2:
                raise ValueError(f"part_points[{part}] needs >= 2 marks, got {len(part_marks)}")
            for row, mark in members:
                if mark in part_marks:
                    raise ValueError(f"guarded_pairs[{row}]: mark {mark} belongs to part {part}")
            self._groups.append((part_marks, members))

    def _records(self, uv):
        """Validated uv (n, 2) and, per pair row, (mark, part_marks, nearest-edge record).

        The last evaluation is kept: a planner asks for the distances (barrier check) and
        then the potential of the same image, which costs one evaluation, not two.
        """
        uv = as_points(uv, "uv")
        if uv.shape[0] != self.n_marks:
            raise ValueError(f"uv must hold {self.n_marks} points, got {uv.shape[0]}")
        key = uv.tobytes()
        if self._last[0] == key:
            return uv, self._last[1]
        records = self._compute_records(uv)
        self._last = (key, records)
        return uv, records

    def _compute_records(self, uv):
        pts = uv.tolist()
        records = [None] * self.count
        for part_marks, members in self._groups:
            hull_pts = [pts[i] for i in part_marks]
            try:
                edges = hull_edges(hull_of_list(hull_pts))
            except ValueError as error:
                numbers = [int(i) + 1 for i in part_marks]  # 1-based, the paper's numbering
                raise ValueError(f"uv: the images of the marks {numbers} coincide") from error
            found = nearest_edges([pts[mark] for _, mark in members], hull_pts, edges)
            for (row, mark), record in zip(members, found):
                records[row] = (mark, part_marks, record)
        return records

    def distances(self, uv) -> np.ndarray:
        """Signed distances delta_jP (count,), pixels: see :func:`occlusion_distances`."""
        return np.array([record[0] for _, _, record in self._records(uv)[1]])

    def potential(self, uv, xi_px, l_px):
        """(V_os, dV_duv (n, 2), delta (count,)): see :func:`occlusion_potential`.

        xi_px and l_px may also be arrays (count,): a threshold and an influence per pair
        (the planner relaxes them to what the start and goal images allow).
        """
        if np.ndim(xi_px) == 0:
            xi_px = check_positive_scalar(xi_px, "xi_px", allow_zero=True)
            l_px = check_positive_scalar(l_px, "l_px")
        uv, records = self._records(uv)
        delta = np.array([record[0] for _, _, record in records])
        if self.count == 0 or np.all(delta >= xi_px + l_px):
            return 0.0, np.zeros_like(uv), delta
        if np.any(delta <= xi_px):
            return np.inf, np.full_like(uv, np.nan), delta
        phi, dphi = _barrier(delta - xi_px, l_px)
        grad = [[0.0, 0.0] for _ in range(self.n_marks)]
        for (mark, part_marks, record), weight in zip(records, dphi.tolist()):
            if weight == 0.0:
                continue
            _, gx, gy, a, b, t = record
            gx, gy = weight * gx, weight * gy
            for index, coefficient in ((mark, 1.0), (part_marks[a], t - 1.0), (part_marks[b], -t)):
                grad[index][0] += coefficient * gx
                grad[index][1] += coefficient * gy
        return float(phi.sum()), np.array(grad), delta


def occlusion_distances(uv, guarded_pairs, part_points) -> np.ndarray:
    """Signed image distances delta_jP (pixels) of each guarded pair (docs/method.md sec. 9.5).

    Args:
        uv: (n, 2) pixel coordinates of all the marks.
        guarded_pairs: sequence of (mark_index j, part_index P) pairs.
        part_points: sequence, per part, of the indices of the marks forming that part; the
            part's image is the convex hull of those marks' images (recomputed each call).

    Returns:
        delta (len(guarded_pairs),): signed distance of mark j's image to part P's image,
        positive outside, negative inside.
    """
    uv = as_points(uv, "uv")
    return GuardedPairs(guarded_pairs, part_points, uv.shape[0]).distances(uv)


def occlusion_potential(uv, guarded_pairs, part_points, xi_px: float, l_px: float):
    """Self-occlusion potential V_os (eqs. 21-22, docs/method.md sec. 5) and its gradient.

    V_os = sum over the guarded pairs (j, P) of phi(delta_jP - xi; l): zero on the safe set
    delta_jP >= xi + l, unbounded as delta_jP -> xi (the paper's d_min). The gradient
    includes the terms on the end points of part P's nearest hull edge (sec. 9.5).

    Args:
        uv, guarded_pairs, part_points: as in :func:`occlusion_distances`.
        xi_px: distance below which mark j is taken as about to be occluded (>= 0).
        l_px: influence length of the potential (> 0).

    Returns:
        (V, dV_duv (n, 2), delta (len(guarded_pairs),)). V = inf and dV_duv = NaN when some
        delta_jP <= xi.
    """
    uv = as_points(uv, "uv")
    return GuardedPairs(guarded_pairs, part_points, uv.shape[0]).potential(uv, xi_px, l_px)
