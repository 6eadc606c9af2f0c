"""The scenario's ``reconstruction`` section: what decides a planar homography's motion.

With every mark on the reference plane the images cannot tell the two decompositions of
the homography apart (docs/method.md sec. 4, "Planar targets";
:func:`ivs_drake.core.planar_choice.choose_planar`). A Drake run gives the planner the
camera displacement the arm measures; this section holds the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .typed_yaml import FieldError, short
from .types import Vec3

#: The largest prior_margin_deg: beyond it no prior could ever decide.
MAX_PRIOR_MARGIN_DEG = 90.0


@dataclass(frozen=True)
class ReconstructionConfig:
    """How a planar target's reconstruction is chosen.

    n_star_prior: the reference plane's rough unit normal n* in the desired camera frame D,
    pointing from the camera to the plane ([0, 0, 1]: a plate facing the desired camera
    head-on), or None (unknown). Used only when the images and the arm's displacement
    leave the two decompositions of a planar homography indistinguishable (without an arm,
    e.g. the ideal loop, it is then what decides).
    prior_margin_deg: how much nearer the arm's displacement (rotation angle plus the angle
    of the translation direction) or n_star_prior must be to one decomposition than to the
    other for it to decide (deg, in (0, 90]); the arm's kinematic and mount errors must stay
    well below it.
    """

    n_star_prior: Vec3 | None = None
    prior_margin_deg: float = 5.0

    def __post_init__(self):
        margin = self.prior_margin_deg
        if not (isinstance(margin, (int, float)) and math.isfinite(margin)
                and 0 < margin <= MAX_PRIOR_MARGIN_DEG):
            raise FieldError("prior_margin_deg", f"must be in (0, {MAX_PRIOR_MARGIN_DEG:g}] "
                             f"deg, got {short(margin)}")
        if self.n_star_prior is not None:
            n = np.asarray(self.n_star_prior, dtype=float)
            if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
                raise FieldError("n_star_prior", "must be 3 finite numbers, not all zero, got "
                                 f"{short(self.n_star_prior)}")

    def n_star_prior_unit(self) -> np.ndarray | None:
        """n_star_prior as a unit vector (3,), or None."""
        if self.n_star_prior is None:
            return None
        n = np.asarray(self.n_star_prior, dtype=float)
        return n / np.linalg.norm(n)

    def prior_margin_rad(self) -> float:
        return math.radians(self.prior_margin_deg)
