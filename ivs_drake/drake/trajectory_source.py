"""TrajectorySource: the planned image trajectories s*(t), ds*/dt, rho*(t) (sec. 3-4).

Teaching by showing: s* is the image seen at the desired pose, given at construction.
At initialization the system reads the first image's features, reconstructs, plans
(once) and fits the timing law; afterwards it outputs the spline at the context time.
With a classic IBVS controller there is no plan: it outputs s* with zero velocity.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ..planning import PlannedTask, plan_task
from ..scenario import Scenario


class TrajectorySource(LeafSystem):
    """Input ports: ``features`` (2n, pixels u0, v0, u1, ...; NaN where not found) and
    ``found`` (n,). Output ports: ``s_star`` (2n), ``s_star_dot`` (2n, pixels/s) and
    ``rho_star`` (n, Z / d*; ones without a trajectory), and ``task`` (abstract: the PlannedTask, None without plan).

    Args:
        scenario: the task's parameters. s_star: (n, 2) desired image (pixels).
        planned: plan from the first image (True) or hold s* (classic IBVS, False).
        potentials: "both", "visibility" or "none" (None: the scenario's choice).
        method: the planner's stages, "auto", "potential-field" or "global" (None: the
            scenario's). accept: optional test of a planned path (see
            :func:`ivs_drake.planning.plan_task`), e.g. the arm's joint-path check.
    """

    def __init__(self, scenario: Scenario, s_star, planned: bool = True,
                 potentials: str | None = None, method: str | None = None, accept=None):
        super().__init__()
        self._scenario, self._potentials, self._planned = scenario, potentials, planned
        self._method, self._accept = method, accept
        self._s_star = np.asarray(s_star, dtype=float)
        n = self._s_star.shape[0]
        if self._s_star.shape != (n, 2) or n != len(scenario.mark_ids()):
            raise ValueError(f"s_star must be ({len(scenario.mark_ids())}, 2), "
                             f"got {self._s_star.shape}")
        self._features = self.DeclareVectorInputPort("features", 2 * n)
        self._found = self.DeclareVectorInputPort("found", n)
        self._task = self.DeclareAbstractState(AbstractValue.Make(None))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._plan)
        self.DeclareVectorOutputPort("s_star", 2 * n, self._calc_s_star)
        self.DeclareVectorOutputPort("s_star_dot", 2 * n, self._calc_s_star_dot)
        self.DeclareVectorOutputPort("rho_star", n, self._calc_rho_star)
        self.DeclareAbstractOutputPort(
            "task", lambda: AbstractValue.Make(None), self._calc_task)

    def _plan(self, context, state):
        if not self._planned:
            return
        if not self._found.Eval(context).astype(bool).all():
            return  # no plan: the run reports the marks missing from the first image
        s_initial = self._features.Eval(context).reshape(-1, 2)
        task = plan_task(self._scenario, self._s_star, s_initial, self._potentials,
                         method=self._method, accept=self._accept)
        state.get_mutable_abstract_state(int(self._task)).set_value(task)

    def task(self, context) -> PlannedTask | None:
        """The PlannedTask stored at initialization; None for classic IBVS, or when a
        mark was missing from the first image."""
        return context.get_abstract_state(int(self._task)).get_value()

    def _trajectory(self, context):
        task = self.task(context)
        return task.trajectory if task is not None and task.trajectory is not None else None

    def _calc_s_star(self, context, output: BasicVector):
        trajectory = self._trajectory(context)
        s = trajectory.s_star(context.get_time()) if trajectory else self._s_star
        output.SetFromVector(s.ravel())

    def _calc_s_star_dot(self, context, output: BasicVector):
        trajectory = self._trajectory(context)
        output.SetFromVector(trajectory.s_star_dot(context.get_time()).ravel() if trajectory
                             else np.zeros(self._s_star.size))

    def _calc_rho_star(self, context, output: BasicVector):
        trajectory = self._trajectory(context)
        output.SetFromVector(trajectory.rho_star(context.get_time()) if trajectory
                             else np.ones(self._s_star.shape[0]))

    def _calc_task(self, context, output):
        output.set_value(self.task(context))
