"""IbvsController: the image-based control law (sec. 5) mapped to joint velocities.

The camera twist T_c of the frame is :meth:`ivs_drake.core.servo_law.ServoLaw.twist` (the
tracking law on the planned reference, classic IBVS or PBVS: one dispatch, shared with the
ideal loop). The twist [v; w] in the camera frame C is mapped to qdot through the camera
Jacobian J_C(q) (damped near singularities, velocity limits kept by uniform scaling, joint
limits kept; :func:`ivs_drake.drake.joint_velocities.joint_velocities`). Safe stop: when any mark
is not found, or the law could not compute a twist (reported on the ``failure`` port),
qdot = 0.

Joint limits are never crossed, and never silently: when keeping them changes the command
(a joint at its limit margin stopped, or the step scaled so that a joint stays inside its
limits), the ``joint_limit`` port flags that joint, and the run ends with the status
"joint_limit" (the camera no longer moves as the law commands).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ...core.pose import invert_pose
from ...core.servo_law import Reference, ServoLaw
from ..camera_jacobian import camera_jacobian, camera_pose
from ..joint_velocities import check_joint_velocity_limits, joint_velocities_unchecked


@dataclass(frozen=True)
class JointCommandParams:
    """How a camera twist becomes joint velocities (a scenario's RobotConfig and camera).

    damping, sigma_threshold: the damped least squares of J_C (damped_pseudoinverse_solve);
    joint_limit_margin_rad: joints stop this far from their limits (rad); period_s: the
    command is held this long (s), so a step never carries a joint past its limit.
    """

    damping: float
    sigma_threshold: float
    joint_limit_margin_rad: float
    period_s: float


class IbvsController(LeafSystem):
    """The servo law and the arm's joint command.

    .. pydrake_system::

        name: IbvsController
        input_ports:
        - features
        - found
        - s_star
        - s_star_dot
        - rho_star
        - depth
        - q
        output_ports:
        - command
        - T_c
        - failure
        - joint_command
        - qdot
        - joint_limit
        - qdot_held

    - ``features``: (2n,) s, pixels [u0, v0, u1, v1, ...] (NaN where a mark is missing).
    - ``found``: (n,) 1.0 where a mark was found.
    - ``s_star``, ``s_star_dot``: (2n,) the reference s*(t) (pixels) and ds*/dt
      (pixels/s), same order; ``rho_star``: (n,) rho*_j = Z_j / d* (dimensionless).
    - ``depth``: (n,) the true Z of each mark in C, metres: read only by a law that uses
      true depths (the classic IBVS baselines).
    - ``q``: (n_q,) the arm's joint positions, rad.
    - ``command``: abstract (T_c, failure), the law computed once per input change
      (Drake's output cache); ``T_c``: (6,) its twist [v; w] of C in W, expressed in C,
      m/s and rad/s; ``failure``: abstract str, why no twist could be computed ("" when
      none).
    - ``joint_command``: abstract (qdot, limit_hit); ``qdot``: (n_q,) this frame's joint
      velocities, rad/s; ``joint_limit``: (n_q,) 1.0 where keeping a joint limit changed
      qdot.
    - ``qdot_held``: (n_q,) the state, rad/s: ``qdot`` sampled every ``params.period_s``
      from t = 0 (the video rate) and held, the joint-velocity command the arm integrates.

    The law is given ``depth`` when it uses true depths and X_DC when it uses the arm's
    measure (its :class:`~ivs_drake.core.laws.LawSpec`).

    Args:
        law: the control law and its parameters (:class:`ivs_drake.core.servo_law.ServoLaw`).
        plant, frame_C: a finalized MultibodyPlant with the arm and its camera frame (for
            J_C only; this system keeps its own plant context).
        params: :class:`JointCommandParams`.
        X_WD: (4, 4) the camera pose at the taught joints (forward kinematics), or None.
            Given, a law that uses a pose prior (pbvs) gets the displacement the arm measures, X_DC = X_WD^-1
            X_WC(q), at every frame (it tells a planar target's two reconstructions
            apart, as the plan's does).
    """

    def __init__(self, law: ServoLaw, plant, frame_C, params: JointCommandParams, *,
                 X_WD=None):
        super().__init__()
        spec = law.spec
        self._X_DW = None if X_WD is None or not spec.uses_pose_prior else invert_pose(X_WD)
        self._uses_depths = spec.uses_depths
        n = len(law.s_goal)
        self._law, self._params = law, params
        self._plant, self._frame_C = plant, frame_C
        self._plant_context = plant.CreateDefaultContext()
        limits = {"damping": params.damping, "sigma_threshold": params.sigma_threshold,
                  "limit_margin_rad": params.joint_limit_margin_rad, "dt_s": params.period_s}
        qdot_max, q_min, q_max = check_joint_velocity_limits(  # once: constant
            plant.num_positions(), qdot_max=plant.GetVelocityUpperLimits(),
            q_min=plant.GetPositionLowerLimits(), q_max=plant.GetPositionUpperLimits(), **limits)
        self._limits = dict(limits, qdot_max=qdot_max, q_min=q_min, q_max=q_max)
        n_q = plant.num_positions()
        self._inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("features", 2 * n), ("found", n), ("s_star", 2 * n), ("s_star_dot", 2 * n),
            ("rho_star", n), ("depth", n), ("q", n_q))}
        self._command = self.DeclareAbstractOutputPort(
            "command", lambda: AbstractValue.Make((np.zeros(6), "")), self._calc_command)
        self._T_c_port = self.DeclareVectorOutputPort(
            "T_c", 6, lambda context, out: out.SetFromVector(self._command.Eval(context)[0]))
        self.DeclareAbstractOutputPort(
            "failure", lambda: AbstractValue.Make(""),
            lambda context, out: out.set_value(self._command.Eval(context)[1]))
        self._joint_command = self.DeclareAbstractOutputPort(
            "joint_command", lambda: AbstractValue.Make((np.zeros(n_q), np.zeros(n_q, bool))),
            self._calc_joint_command)
        self.DeclareVectorOutputPort(
            "qdot", n_q, lambda context, out: out.SetFromVector(
                self._joint_command.Eval(context)[0]))
        self.DeclareVectorOutputPort(
            "joint_limit", n_q, lambda context, out: out.SetFromVector(
                self._joint_command.Eval(context)[1].astype(float)))
        # The command is sampled at the video rate and held (a zero-order hold of its own):
        # an unrestricted update, so that it is computed with the frame's other updates
        # (the FeatureExtractor's commit) from the frame's state, the same evaluation the
        # monitor and the loggers read (Drake's output cache): one law per frame.
        self._held = self.DeclareDiscreteState(n_q)
        self.DeclarePeriodicUnrestrictedUpdateEvent(params.period_s, 0.0, self._hold)
        self.DeclareStateOutputPort("qdot_held", self._held)

    def _hold(self, context, state):
        state.get_mutable_discrete_state(self._held).SetFromVector(
            self._joint_command.Eval(context)[0])

    def _read(self, context, name):
        return self._inputs[name].Eval(context)

    def _calc_command(self, context, output):
        """(T_c (6,), failure message) of the control law; zero twist on a safe stop."""
        found = self._read(context, "found").astype(bool)
        if not found.all():
            output.set_value((np.zeros(6), ""))  # safe stop, before reading anything else
            return
        reference = Reference(self._read(context, "s_star").reshape(-1, 2),
                              self._read(context, "s_star_dot").reshape(-1, 2),
                              self._read(context, "rho_star"))
        Z = self._read(context, "depth") if self._uses_depths else None
        X_DC = None
        if self._X_DW is not None:
            self._plant.SetPositions(self._plant_context, self._read(context, "q"))
            X_DC = self._X_DW @ camera_pose(self._plant, self._plant_context, self._frame_C)
        output.set_value(self._law.twist(self._read(context, "features").reshape(-1, 2), found,
                                         reference, Z, X_DC))

    def _calc_joint_command(self, context, output):
        """(qdot (n_q,), limit_hit (n_q,) bool) of the twist on the ``T_c`` port."""
        n_q = self._plant.num_positions()
        T_c = self._T_c_port.Eval(context)
        if not np.any(T_c):
            output.set_value((np.zeros(n_q), np.zeros(n_q, dtype=bool)))
            return
        q = self._read(context, "q")
        self._plant.SetPositions(self._plant_context, q)
        J = camera_jacobian(self._plant, self._plant_context, self._frame_C)
        if not np.isfinite(J).all():  # T_c is: ServoLaw.twist refuses a non-finite one
            raise ValueError(f"the camera Jacobian is not finite at q = {q}")
        qdot, info = joint_velocities_unchecked(J, T_c, q, **self._limits)
        output.set_value((np.asarray(qdot, dtype=float),
                          np.asarray(info["limit_hit"], dtype=bool).copy()))
