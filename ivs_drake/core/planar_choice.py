"""Which of the two decompositions of a planar homography is the camera's motion.

With every mark on the reference plane Pi, the homography H of eq. 12 has two
decompositions H = R_DC^T - R_DC^T t n*^T that put every mark in front of both cameras
(Faugeras and Lustman 1988): the images alone cannot tell them apart. Both also give the
same side of Pi to the current camera (det H = 1 - n*^T t is shared), so "the plate faces
both cameras" refuses both or neither. :func:`choose_planar` decides with what the robot
knows besides the images (docs/method.md sec. 4, "Planar targets"), in this order:

1. the images: a decomposition with a mark behind a camera, or with the current camera
   behind Pi (the plate seen from its back), is dropped; one left is chosen ("images");
2. the motion prior: the camera displacement X_DC the robot measures (the arm's forward
   kinematics at the taught and the current joint readings, through the camera mount
   estimate). The decomposition whose (R_DC, t / |t|) is nearer it is chosen ("arm") when
   it is nearer by at least ``margin_rad``; the distance is the rotation angle of
   R_DC_prior^T R_DC plus the angle between t and p_DC_prior (radians);
3. the normal prior: a rough n* in D (the scenario's ``reconstruction.n_star_prior``); the
   decomposition whose n* is nearer it by at least ``margin_rad`` is chosen ("normal prior").

Two decompositions nearer each other than ``margin_rad`` are the same motion for every
purpose of the method: the nearer to a prior (or the first) is chosen ("either"). Otherwise,
when neither prior decides, :class:`AmbiguousReconstruction` says so.
"""

from __future__ import annotations

import itertools

import numpy as np

from .rotation import rotation_angle_between

#: How the decomposition was chosen (Reconstruction.chosen_by): "unique" (one decomposition
#: had the plane in front of D), "off-plane marks" (marks off Pi decide, eq. 16), and the
#: rules of :func:`choose_planar`.
CHOSEN_BY = ("unique", "off-plane marks", "images", "arm", "normal prior", "either")


class AmbiguousReconstruction(ValueError):
    """The two decompositions of a planar homography stay indistinguishable."""


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """The angle (rad, in [0, pi]) of R_a^T R_b, R_a and R_b (3, 3) rotations."""
    return float(rotation_angle_between(R_a[None], R_b)[0])


def vector_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad, in [0, pi]) between two nonzero vectors (3,)."""
    cos = float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def motion_distance(R_DC, t, X_DC_prior) -> float:
    """The distance (rad) of a decomposition (R_DC (3, 3), t (3,)) to a measured camera
    displacement X_DC_prior (4, 4): the angle of R_DC_prior^T R_DC plus the angle between t
    and p_DC_prior (the latter left out when either is zero: a pure rotation)."""
    R_prior, p_prior = X_DC_prior[:3, :3], X_DC_prior[:3, 3]
    distance = rotation_angle(R_prior, R_DC)
    if np.linalg.norm(p_prior) > 0 and np.linalg.norm(t) > 0:
        distance += vector_angle(t, p_prior)
    return distance


def choose_planar(candidates, valid, *, X_DC_prior=None, n_star_prior=None,
                  margin_rad: float) -> tuple[int, str]:
    """(index, rule) of the decomposition to keep among two planar ones (module docstring).

    Args:
        candidates: [(R_DC (3, 3), t (3,), n* (3,))], the decompositions with Pi in front
            of D (:func:`ivs_drake.core.reconstruction.reconstruct`).
        valid: (len(candidates),) bool, those with every mark in front of both cameras and
            the current camera in front of Pi (rule 1).
        X_DC_prior: (4, 4) the measured displacement of C in D, or None.
        n_star_prior: (3,) unit rough normal of Pi in D, or None.
        margin_rad: how much nearer to a prior the chosen decomposition must be (rad, >= 0;
            0: the nearer wins, a tie the first).

    Raises:
        AmbiguousReconstruction: neither rule decides.
        ValueError: no candidate is valid.
    """
    if not (np.isfinite(margin_rad) and margin_rad >= 0):
        raise ValueError(f"margin_rad must be finite and >= 0, got {margin_rad}")
    kept = [i for i in range(len(candidates)) if valid[i]]
    if not kept:
        raise ValueError("every decomposition of the homography puts a mark behind a camera "
                         "or the current camera behind the reference plane")
    if len(kept) == 1:
        return kept[0], "images"
    priors = []
    if X_DC_prior is not None:
        priors.append(("arm", [motion_distance(*candidates[i][:2], X_DC_prior) for i in kept]))
    if n_star_prior is not None:
        priors.append(("normal prior", [vector_angle(candidates[i][2], n_star_prior)
                                        for i in kept]))
    apart = max(_separation(candidates[i], candidates[j])
                for i, j in itertools.combinations(kept, 2))
    if apart < margin_rad:  # the same motion for the method: the nearer to the first prior
        return kept[int(np.argmin(priors[0][1])) if priors else 0], "either"
    for rule, distances in priors:
        order = np.argsort(distances, kind="stable")
        if distances[order[1]] - distances[order[0]] >= margin_rad:
            return kept[order[0]], rule
    told = ", ".join(f"{rule}: {np.degrees(d[0]):.1f} and {np.degrees(d[1]):.1f} deg off"
                     for rule, d in priors) or "no prior given"
    (R_a, _, n_a), (R_b, _, n_b) = (candidates[i] for i in kept)
    raise AmbiguousReconstruction(
        "all marks are coplanar and the two decompositions of the homography fit both "
        f"images alike ({told}; their rotations differ by "
        f"{np.degrees(rotation_angle(R_a, R_b)):.1f} deg, their plane normals by "
        f"{np.degrees(vector_angle(n_a, n_b)):.1f} deg); give the reference plane's rough "
        "normal in the desired camera frame, reconstruction.n_star_prior (e.g. [0, 0, 1] "
        "for a plate facing the desired camera)")


def _separation(a, b) -> float:
    """How far apart two decompositions (R_DC, t, n*) are (rad): the rotation angle between
    them plus the angles between their t and between their n*."""
    (R_a, t_a, n_a), (R_b, t_b, n_b) = a, b
    return rotation_angle(R_a, R_b) + vector_angle(t_a, t_b) + vector_angle(n_a, n_b)
