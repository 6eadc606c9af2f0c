"""Convex primitives of a workcell (boxes, cylinders, spheres) and the segments they cut.

Ground truth and the planner both ask one question of a workcell's obstacles: does the
line of sight from a camera centre to a mark pass through one? (The arm's collisions are
Drake's signed-distance queries, :mod:`ivs_drake.drake.workcell`; this is only the
lines of sight, the part of the question Drake has no query for.) All positions are in
one frame F, in metres.

A primitive has its own frame O (pose X_FO): a box is centred on O's origin with the
sides ``size_m`` along O's axes; a cylinder is centred on O's origin with its axis along
O's z (``radius_m``, ``length_m``); a sphere is centred on O's origin (``radius_m``).
A ``margin_m`` grows every primitive by that much on every side (a box's half sizes, a
cylinder's radius and half length, a sphere's radius): the grown primitive contains every
point within margin_m of the original one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import as_finite_array, check_positive_scalar, check_rotation

SHAPES = ("box", "cylinder", "sphere")


@dataclass(frozen=True, eq=False)
class Primitive:
    """One convex obstacle in frame F.

    name: its label in messages ("post", "table"). shape: one of SHAPES. X_FO: (4, 4) its
    pose. half_m: (3,) half sizes along O's axes: a box's half sides; a cylinder's
    (radius, radius, half length); a sphere's (radius, radius, radius).
    """

    name: str
    shape: str
    X_FO: np.ndarray
    half_m: np.ndarray

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"{self.name}: shape must be one of {SHAPES}, got {self.shape!r}")
        X = as_finite_array(self.X_FO, f"{self.name}: X_FO", (4, 4))
        check_rotation(X[:3, :3], f"{self.name}: X_FO rotation")
        half = as_finite_array(self.half_m, f"{self.name}: half_m", (3,))
        for value in half:
            check_positive_scalar(float(value), f"{self.name}: half size")
        object.__setattr__(self, "X_FO", X)
        object.__setattr__(self, "half_m", half)

    @classmethod
    def box(cls, name: str, X_FO, size_m) -> Primitive:
        return cls(name, "box", X_FO, 0.5 * np.asarray(size_m, dtype=float))

    @classmethod
    def cylinder(cls, name: str, X_FO, radius_m: float, length_m: float) -> Primitive:
        return cls(name, "cylinder", X_FO, np.array([radius_m, radius_m, 0.5 * length_m]))

    @classmethod
    def sphere(cls, name: str, X_FO, radius_m: float) -> Primitive:
        return cls(name, "sphere", X_FO, np.full(3, float(radius_m)))

    def moved(self, X_GF) -> Primitive:
        """The same primitive expressed in frame G (X_GF (4, 4): F in G)."""
        return Primitive(self.name, self.shape, np.asarray(X_GF, dtype=float) @ self.X_FO,
                         self.half_m)

    def in_frame_O(self, p_F) -> np.ndarray:
        """Points p_F (..., 3) in F expressed in O."""
        return (np.asarray(p_F, dtype=float) - self.X_FO[:3, 3]) @ self.X_FO[:3, :3]

    def contains(self, p_F, margin_m: float = 0.0) -> np.ndarray:
        """(...,) bool: the points p_F (..., 3) inside the primitive grown by margin_m."""
        p = self.in_frame_O(p_F)
        h = self.half_m + margin_m
        if self.shape == "box":
            return np.all(np.abs(p) <= h, axis=-1)
        if self.shape == "sphere":
            return np.sum(p * p, axis=-1) <= h[0] ** 2
        return (np.sum(p[..., :2] ** 2, axis=-1) <= h[0] ** 2) & (np.abs(p[..., 2]) <= h[2])

    def entry(self, p_a, p_b, margin_m: float = 0.0) -> np.ndarray:
        """(...,) the fraction lam in [0, 1] at which the segment p_a -> p_b (..., 3 each,
        broadcast) first enters the primitive grown by margin_m (a number, or an array
        broadcast with the segments' shape), or inf where it does not (0 where p_a is
        inside)."""
        a, b = np.broadcast_arrays(self.in_frame_O(p_a), self.in_frame_O(p_b))
        d = b - a
        h = self.half_m + np.asarray(margin_m, dtype=float)[..., None]
        if self.shape == "box":
            low, high = _slab(a, d, h)
        elif self.shape == "sphere":
            low, high = _ball(a, d, h[..., 0])
        else:  # the disk's slab along z, met with the infinite cylinder about z
            low, high = _slab(a[..., 2:], d[..., 2:], h[..., 2:])
            low_r, high_r = _ball(a[..., :2], d[..., :2], h[..., 0])
            low, high = np.maximum(low, low_r), np.minimum(high, high_r)
        low = np.maximum(low, 0.0)
        return np.where((low <= high) & (low <= 1.0), low, np.inf)


def _slab(a, d, h) -> tuple[np.ndarray, np.ndarray]:
    """The interval of lam where a + lam d (..., k) lies in the box |x_k| <= h_k (k axes):
    (low, high), low > high when never."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-h - a) / d, (h - a) / d
    parallel = d == 0
    inside = np.abs(a) <= h
    t_min = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_max = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return t_min.max(axis=-1), t_max.min(axis=-1)


def _ball(a, d, r) -> tuple[np.ndarray, np.ndarray]:
    """The interval of lam where |a + lam d| <= r (a, d (..., k)): (low, high), low > high
    when never."""
    dd = np.sum(d * d, axis=-1)
    ad = np.sum(a * d, axis=-1)
    aa = np.sum(a * a, axis=-1) - r * r
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = ad * ad - dd * aa
        root = np.sqrt(np.maximum(disc, 0.0))
        low, high = (-ad - root) / dd, (-ad + root) / dd
    still = dd == 0  # a point: inside or never
    low = np.where(still, np.where(aa <= 0, -np.inf, np.inf), np.where(disc >= 0, low, np.inf))
    high = np.where(still, np.where(aa <= 0, np.inf, -np.inf),
                    np.where(disc >= 0, high, -np.inf))
    return low, high


def first_hit(primitives, p_a, p_b, margin_m: float = 0.0) -> np.ndarray:
    """(...,) int: the index in ``primitives`` of the first one the segment p_a -> p_b
    (..., 3 each, broadcast) enters (grown by margin_m: a number, or one array per
    primitive broadcast with the segments' shape), -1 where none does.

    Example: the obstacle hiding each of n marks p_FM (n, 3) from a camera at p_FC (3,) is
    first_hit(primitives, p_FC, p_FM)."""
    shape = np.broadcast_shapes(np.shape(p_a), np.shape(p_b))[:-1]
    if not len(primitives):
        return np.full(shape, -1, dtype=np.intp)
    margins = margin_m if np.ndim(margin_m) else [margin_m] * len(primitives)
    lam = np.stack([np.broadcast_to(o.entry(p_a, p_b, m), shape)
                    for o, m in zip(primitives, margins, strict=True)])
    index = lam.argmin(axis=0)
    return np.where(np.isfinite(lam.min(axis=0)), index, -1)
