"""ImageTrajectorySource: the planned image trajectories s*(t), ds*/dt, rho*(t) (sec. 3-4).

The plan is made before the diagram is built (:mod:`ivs_drake.drake.prepare`: the
reconstruction, the planned path and the timing law from the taught and the first image);
this system outputs its spline at the context's time. With a classic law (no trajectory)
it outputs the goal image s* with zero velocity and rho* = 1.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ...core.servo_law import Reference
from ...core.timing import ImageTrajectory, SampledReference


class ImageTrajectorySource(LeafSystem):
    """The reference the tracking law follows (no inputs; a time-varying source).

    .. pydrake_system::

        name: ImageTrajectorySource
        output_ports:
        - reference
        - s_star
        - s_star_dot
        - rho_star

    - ``reference``: abstract :class:`ivs_drake.core.servo_law.Reference` at the context's
      time, the three below together (evaluated once per time).
    - ``s_star``: (2n,) s*(t), pixels [u0, v0, u1, v1, ...] in the desired image.
    - ``s_star_dot``: (2n,) ds*/dt, pixels/s, same order.
    - ``rho_star``: (n,) rho*_j(t) = Z_j / d* along the plan (dimensionless; ones without
      a trajectory).

    Args:
        s_goal: (n, 2) the desired image s* taught by showing (pixels): the output of a
            run with no trajectory, and the shape every trajectory must have.
        trajectory: the timed plan (:class:`ivs_drake.core.timing.ImageTrajectory`), or
            None to hold s_goal (the classic laws).
        period_s: the video period T (s), or None: with a period, the reference at the
            video times k T is evaluated once, when the system is built
            (:class:`ivs_drake.core.timing.SampledReference`), and the spline is
            evaluated only at other times; the outputs are the same bit for bit.
    """

    def __init__(self, s_goal, trajectory: ImageTrajectory | None = None, *,
                 period_s: float | None = None):
        super().__init__()
        s_goal = np.asarray(s_goal, dtype=float)
        n = len(s_goal)
        if s_goal.shape != (n, 2) or not np.isfinite(s_goal).all():
            raise ValueError(f"s_goal must be a finite (n, 2) array, got shape {s_goal.shape}")
        if trajectory is not None and trajectory.s_star(0.0).shape != s_goal.shape:
            raise ValueError(f"the trajectory has {trajectory.s_star(0.0).shape[0]} marks, "
                             f"s_goal {n}")
        self._hold, self._trajectory = Reference.hold(s_goal), trajectory
        self._sampled = (SampledReference(trajectory, period_s)
                         if trajectory is not None and period_s is not None else None)
        # The three vectors are evaluated together, once per time (Drake's output cache).
        self._reference = self.DeclareAbstractOutputPort(
            "reference", lambda: AbstractValue.Make(self._hold),
            lambda context, out: out.set_value(self.reference(context.get_time())),
            prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("s_star", 2 * n, self._calc_s_star)
        self.DeclareVectorOutputPort("s_star_dot", 2 * n, self._calc_s_star_dot)
        self.DeclareVectorOutputPort("rho_star", n, self._calc_rho_star)

    @property
    def trajectory(self) -> ImageTrajectory | None:
        return self._trajectory

    @property
    def references(self) -> tuple[Reference, ...]:
        """The references this source outputs at the video times (those of its
        SampledReference, empty without one), e.g. for ServoLaw.prepare."""
        return self._sampled.references if self._sampled is not None else ()

    def reference(self, t_s: float) -> Reference:
        """The reference at time t_s (s)."""
        if self._trajectory is None:
            return self._hold
        return (self._sampled or self._trajectory).reference(t_s)

    def _calc_s_star(self, context, output: BasicVector):
        output.SetFromVector(self._reference.Eval(context).s_star.ravel())

    def _calc_s_star_dot(self, context, output: BasicVector):
        output.SetFromVector(self._reference.Eval(context).s_star_dot.ravel())

    def _calc_rho_star(self, context, output: BasicVector):
        output.SetFromVector(self._reference.Eval(context).rho_star)
