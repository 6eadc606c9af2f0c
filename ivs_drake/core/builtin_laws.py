"""The built-in control laws (sec. 5 and the baselines), each registered in one line by
:func:`register` (:mod:`ivs_drake.core.laws` calls it on its first use).

- ``planned``: the tracking law of sec. 5 on the reference s*(t), ds*/dt, rho*(t) with the
  estimate of d* (:func:`~ivs_drake.core.control.tracking_law`);
- ``ibvs-current`` | ``ibvs-desired`` | ``ibvs-mean``: classic IBVS to the goal image s*
  with L at the current, the desired or the mean features and their TRUE depths (the
  baselines' most favourable case, :func:`~ivs_drake.core.control.ibvs_law`);
- ``pbvs``: position-based servoing on the pose reconstructed from s* and s at every frame
  (sec. 3.1, :func:`~ivs_drake.core.control.pbvs_from_images`).

Each is a class built with the run's parameters (a :class:`~ivs_drake.core.servo_law.ServoLaw`)
whose ``twist`` runs the law's unchecked kernel (the parameters were validated once).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from .control import (
    IBVS_LAWS,
    InteractionModels,
    ibvs_law_unchecked,
    pbvs_from_images,
    tracking_law_unchecked,
)
from .laws import LawFailure


class TrackingLaw:
    """The paper's law (sec. 5): T_c = -lambda L^+ (s - s*(t)) + L^+ ds*/dt, L at s*(t)
    with Z = rho*(t) d*_est; its models L^+ factored before the run (:meth:`prepare`)."""

    def __init__(self, params):
        self.params = params
        self.models = InteractionModels(params.K)

    def prepare(self, references) -> None:
        """Factor L^+ at every reference of the run (one batched SVD)."""
        p = self.params
        self.models.prepare(np.array([reference.s_star for reference in references]),
                            np.array([reference.rho_star * p.d_star_est_m
                                      for reference in references]))

    def twist(self, s, reference, Z=None, X_DC_prior=None) -> np.ndarray:
        p = self.params
        return tracking_law_unchecked(s, reference.s_star, reference.s_star_dot,
                                      reference.rho_star, p.d_star_est_m, p.K, p.lambda_per_s,
                                      self.models)


class ClassicIbvs:
    """Classic IBVS to s*, L at the current (``variant`` "current"), the desired or the
    mean features, with the frame's TRUE depths Z and the goal's Z*."""

    def __init__(self, params, variant: str):
        self.params, self.variant = params, variant
        self.models = InteractionModels(params.K)
        if variant == "desired":  # L at the goal: one model for the whole run
            self.models.prepare(params.s_goal[None], params.Z_goal[None])

    def twist(self, s, reference, Z=None, X_DC_prior=None) -> np.ndarray:
        p = self.params
        if Z is None:
            raise ValueError(f"the ibvs-{self.variant} law needs the frame's depths Z")
        return ibvs_law_unchecked(s, p.s_goal, Z, p.Z_goal, p.K, p.lambda_per_s, self.variant,
                                  self.models)


class Pbvs:
    """PBVS on the pose reconstructed from s* and s at every frame; the displacement the
    arm measures (X_DC_prior) chooses a planar target's decomposition."""

    def __init__(self, params):
        self.params = params

    def twist(self, s, reference, Z=None, X_DC_prior=None) -> np.ndarray:
        p = self.params
        try:
            T_c, _ = pbvs_from_images(s, p.s_goal, p.K, p.reference_indices, p.d_star_est_m,
                                      p.lambda_per_s, X_DC_prior=X_DC_prior)
        except ValueError as error:
            raise LawFailure(f"reconstruction: {error}") from None
        return T_c


def register(register_law) -> None:
    """Register the built-in laws (in the order of the command line's listing)."""
    register_law("planned", TrackingLaw, tracks_plan=True,
                 caption="the planned law (paper sec. 5)",
                 description="tracks the planned image trajectories (the paper's method)")
    for variant in IBVS_LAWS:
        register_law(f"ibvs-{variant}", partial(ClassicIbvs, variant=variant), uses_depths=True,
                     caption=f"classic IBVS ({variant})",
                     description=f"classic IBVS to s*, L at the {variant} features")
    register_law("pbvs", Pbvs, uses_pose_prior=True, caption="PBVS",
                 description="position-based servoing on the reconstructed pose")
