"""One servo step: the camera twist of a frame for any of the control laws (sec. 5).

The ideal loop (ivs_drake.servo.ideal_loop) and the Drake controller system
(ivs_drake.drake.systems.ibvs_controller.IbvsController) both call :meth:`ServoLaw.twist`,
so the laws are dispatched in one place: the law registered under the run's ``controller``
name (:mod:`ivs_drake.core.laws`; the built-in ones: :mod:`ivs_drake.core.builtin_laws`).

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
from .laws import LawFailure, LawSpec, law_spec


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
    """A control law with its parameters, fixed for a run: what a law's factory is given
    (:mod:`ivs_drake.core.laws`).

    Attributes:
        law: the name of a registered law (:func:`ivs_drake.core.laws.law_names`: the
            built-in "planned", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs").
        K: (3, 3) the model intrinsics (pixels) the method uses.
        lambda_per_s: the gain lambda (1/s) of every law.
        d_star_est_m: the estimate of d* (metres).
        s_goal: (n, 2) the desired image s*, taught by showing (pixels).
        Z_goal: (n,) its true depths (metres): for the laws that use true depths.
        reference_indices: the marks on the reference plane Pi (pbvs's reconstruction).
    """

    law: str
    K: np.ndarray
    lambda_per_s: float
    d_star_est_m: float
    s_goal: np.ndarray
    Z_goal: np.ndarray
    reference_indices: tuple[int, ...] = ()
    _impl: object = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        spec = law_spec(self.law, "law")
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
        object.__setattr__(self, "_impl", spec.factory(self))

    @property
    def spec(self) -> LawSpec:
        """The registered law's :class:`~ivs_drake.core.laws.LawSpec` (what it is given)."""
        return law_spec(self.law, "law")

    def prepare(self, references) -> None:
        """Let the law factor its models at the references it will be asked for, e.g. a
        :class:`~ivs_drake.core.timing.SampledReference`'s ``references`` (the plan's video
        frames and its final hold): the tracking law's L^+ in one batched SVD, known before
        the run starts. :meth:`twist` is bit for bit the same, with or without; it is
        faster at a prepared reference. Nothing to do for a law without ``prepare``."""
        prepare = getattr(self._impl, "prepare", None)
        if prepare is not None and references:
            prepare(references)

    def twist(self, s, found, reference: Reference, Z=None, X_DC_prior=None
              ) -> tuple[np.ndarray, str]:
        """(T_c (6,) = [v; w] in C, m/s and rad/s; failure) of one frame.

        Args:
            s: (n, 2) the features of the frame (pixels; NaN where not found); found (n,).
            reference: the law's reference at the frame's time (:class:`Reference`).
            Z: (n,) the true depths of the frame (metres): the laws that use them
                (``spec.uses_depths``, classic IBVS).
            X_DC_prior: (4, 4) the camera displacement C in D the robot measures (the laws
                with ``spec.uses_pose_prior``, pbvs; optional): it chooses between the two
                decompositions of a planar target's homography
                (:func:`.planar_choice.choose_planar`).

        failure is "" or why no twist could be computed (the law raised
        :class:`~ivs_drake.core.laws.LawFailure`, e.g. pbvs: the reconstruction failed);
        T_c is then zero, as on a frame with a mark missing.

        The laws run unchecked (the parameters were validated when the law was made);
        ValueError when the twist is not a finite (6,) vector: e.g. a NaN or inf in s, the
        reference or Z for a mark said to be found.
        """
        if not np.all(found):
            return np.zeros(6), ""  # safe stop
        try:
            T_c = self._impl.twist(s, reference, Z, X_DC_prior)
        except LawFailure as failure:
            return np.zeros(6), str(failure) or f"the {self.law} law gave no twist"
        T_c = np.asarray(T_c, dtype=float)
        if T_c.shape != (6,):
            raise ValueError(f"the {self.law} law gave a twist of shape {T_c.shape}, not (6,)")
        if not np.isfinite(T_c).all():
            raise ValueError(f"the {self.law} law gave a non-finite twist {T_c}: the "
                             f"features s, the reference or the depths Z hold NaN or inf")
        return T_c, ""
