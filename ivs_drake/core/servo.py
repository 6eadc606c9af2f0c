"""One servo step: the camera twist of a frame for any of the control laws (sec. 5).

The ideal loop (ivs_drake.servo.ideal_loop) and the Drake controller system
(ivs_drake.drake.ibvs_controller.IbvsController) both call :meth:`ServoLaw.twist`, so
the laws are dispatched in one place:

- ``planned``: the tracking law of sec. 5 on the reference s*(t), ds*/dt, rho*(t) with the
  estimate of d* (:func:`~ivs_drake.core.control.tracking_law`);
- ``ibvs-current`` | ``ibvs-desired`` | ``ibvs-mean``: classic IBVS to the goal image s*
  with L at the current, the desired or the mean features and their TRUE depths (the
  baselines' most favourable case, :func:`~ivs_drake.core.control.ibvs_law`);
- ``pbvs``: position-based servoing on the pose reconstructed from s* and s at every frame
  (sec. 3.1, :func:`~ivs_drake.core.control.pbvs_from_images`).

Safe stop: a frame with a mark missing gives the zero twist (never servo on a guess).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._checks import (
    as_finite_array,
    as_points,
    check_positive_depths,
    check_positive_scalar,
    same_count,
)
from .camera import check_intrinsic_matrix
from .control import (
    IBVS_LAWS,
    InteractionModels,
    ibvs_law_unchecked,
    pbvs_from_images,
    tracking_law_unchecked,
)


@dataclass(frozen=True)
class Reference:
    """What the law tracks at a frame: s*(t) and ds*/dt (n, 2: pixels, pixels/s) and
    rho*(t) (n,: Z / d*). Without a planned trajectory: the goal image, zero velocity and
    ones."""

    s_star: np.ndarray
    s_star_dot: np.ndarray
    rho_star: np.ndarray

    @staticmethod
    def hold(s_goal) -> Reference:
        """The constant reference of the classic laws: s* = s_goal, at rest."""
        s_goal = np.asarray(s_goal, dtype=float)
        return Reference(s_goal, np.zeros_like(s_goal), np.ones(len(s_goal)))


@dataclass(frozen=True)
class ServoLaw:
    """A control law with its parameters, fixed for a run.

    Attributes:
        law: "planned", "pbvs" or "ibvs-" + one of core.control.IBVS_LAWS (the run
            option ivs_drake.scenario.choices.CONTROLLERS).
        K: (3, 3) the model intrinsics (pixels) the method uses.
        lambda_per_s: the gain lambda (1/s) of every law.
        d_star_est_m: the estimate of d* (metres): planned and pbvs.
        s_goal: (n, 2) the desired image s*, taught by showing (pixels).
        Z_goal: (n,) its true depths (metres): classic IBVS only.
        reference_indices: the marks on the reference plane Pi (pbvs's reconstruction).
    """

    law: str
    K: np.ndarray
    lambda_per_s: float
    d_star_est_m: float
    s_goal: np.ndarray
    Z_goal: np.ndarray
    reference_indices: tuple[int, ...] = ()
    _models: InteractionModels = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        laws = ("planned", "pbvs", *(f"ibvs-{law}" for law in IBVS_LAWS))
        if self.law not in laws:
            raise ValueError(f"law must be one of {', '.join(map(repr, laws))}, "
                             f"got {self.law!r}")
        # Validated once: twist() runs the laws' unchecked kernels at every frame.
        for name in ("lambda_per_s", "d_star_est_m"):
            object.__setattr__(self, name, check_positive_scalar(getattr(self, name), name))
        object.__setattr__(self, "K", check_intrinsic_matrix(self.K))
        s_goal = as_points(self.s_goal, "s_goal")
        Z_goal = check_positive_depths(as_finite_array(self.Z_goal, "Z_goal", (None,)),
                                       "Z_goal")
        same_count("s_goal", s_goal, "Z_goal", Z_goal)
        object.__setattr__(self, "s_goal", s_goal)
        object.__setattr__(self, "Z_goal", Z_goal)
        object.__setattr__(self, "_models", InteractionModels(self.K))
        if self.law == "ibvs-desired":  # L at the goal: one model for the whole run
            self._models.prepare(s_goal[None], Z_goal[None])

    def prepare(self, references) -> None:
        """Factor the tracking law's model L^+ at the references it will be asked for,
        e.g. a :class:`~ivs_drake.core.timing.SampledReference`'s ``references`` (the
        plan's video frames and its final hold): one batched SVD for them all, known
        before the run starts. :meth:`twist` is bit for bit the same, with or without;
        it is faster at a prepared reference. Nothing to do for the other laws."""
        if self.law != "planned" or not references:
            return
        self._models.prepare(np.array([reference.s_star for reference in references]),
                             np.array([reference.rho_star * self.d_star_est_m
                                       for reference in references]))

    def twist(self, s, found, reference: Reference, Z=None, X_DC_prior=None
              ) -> tuple[np.ndarray, str]:
        """(T_c (6,) = [v; w] in C, m/s and rad/s; failure) of one frame.

        Args:
            s: (n, 2) the features of the frame (pixels; NaN where not found); found (n,).
            reference: the law's reference at the frame's time (:class:`Reference`).
            Z: (n,) the true depths of the frame (metres): classic IBVS only.
            X_DC_prior: (4, 4) the camera displacement C in D the robot measures (pbvs
                only, optional): it chooses between the two decompositions of a planar
                target's homography (:func:`.planar_choice.choose_planar`).

        failure is "" or why no twist could be computed (pbvs: the reconstruction
        failed); T_c is then zero, as on a frame with a mark missing.

        The laws run unchecked (the parameters were validated when the law was made);
        ValueError when the twist is not finite: a NaN or inf in s, the reference or Z
        for a mark said to be found.
        """
        if not np.all(found):
            return np.zeros(6), ""  # safe stop
        if self.law == "planned":
            T_c = tracking_law_unchecked(s, reference.s_star, reference.s_star_dot,
                                         reference.rho_star, self.d_star_est_m, self.K,
                                         self.lambda_per_s, self._models)
        elif self.law == "pbvs":
            try:
                T_c, _ = pbvs_from_images(s, self.s_goal, self.K, self.reference_indices,
                                          self.d_star_est_m, self.lambda_per_s,
                                          X_DC_prior=X_DC_prior)
            except ValueError as error:
                return np.zeros(6), f"reconstruction: {error}"
        else:
            if Z is None:
                raise ValueError(f"the {self.law} law needs the frame's depths Z")
            T_c = ibvs_law_unchecked(s, self.s_goal, Z, self.Z_goal, self.K,
                                     self.lambda_per_s, self.law.removeprefix("ibvs-"),
                                     self._models)
        if not np.isfinite(T_c).all():
            raise ValueError(f"the {self.law} law gave a non-finite twist {T_c}: the "
                             f"features s, the reference or the depths Z hold NaN or inf")
        return T_c, ""
