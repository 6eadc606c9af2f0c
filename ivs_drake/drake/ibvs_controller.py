"""IbvsController: the image-based control law (sec. 5) mapped to joint velocities.

T_c = -lambda L^+ (s - s*(t)) + L^+ ds*/dt with L at s*(t), rho*(t) and the estimate of
d* (the planned law, :func:`ivs_drake.core.control.tracking_law`), classic IBVS to s*
(:func:`ivs_drake.core.control.ibvs_law`), or PBVS on the pose reconstructed from s* and
s at every frame (:func:`ivs_drake.core.control.pbvs_from_images`). The twist [v; w] in
the camera frame C is mapped to qdot through the camera Jacobian J_C(q) (damped near
singularities, velocity limits kept by uniform scaling, joint limits kept;
:func:`ivs_drake.drake.kinematics.joint_velocities`). Safe stop: when any mark is not
found, or the reconstruction fails (reported on the ``failure`` port), qdot = 0.

Joint limits are never crossed, and never silently: when keeping them changes the command
(a joint at its limit margin stopped, or the step scaled so that a joint stays inside its
limits), the ``joint_limit`` port flags that joint, and the run ends with the status
"joint_limit" (the camera no longer moves as the law commands).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ..choices import CONTROLLERS
from ..core.control import ibvs_law, pbvs_from_images, tracking_law
from ..scenario import Scenario
from .kinematics import camera_jacobian, joint_velocities


class IbvsController(LeafSystem):
    """Input ports: ``features`` (2n pixels, NaN where missing), ``found`` (n), ``s_star``,
    ``s_star_dot`` (2n), ``rho_star`` (n), ``depth`` (n, metres: the depths Z used by the
    classic laws; unused by ``planned`` and ``pbvs``), ``q`` (6). Output ports: ``qdot``
    (6, rad/s), ``T_c`` (6, the commanded camera twist [v; w] in C, m/s and rad/s) and
    ``failure`` (abstract str: why no command could be computed, e.g. the reconstruction
    of ``pbvs`` failed; "" otherwise), both read from ``command`` (abstract (T_c, failure):
    the law computed once per input change, Drake's output cache); ``joint_limit`` (6: 1.0
    for each joint whose limit changed this command, see the module docstring), read with
    ``qdot`` from ``joint_command`` (abstract (qdot, limit_hit)).

    Args:
        scenario: gains, d* estimate, robot limits (scenario.robot).
        plant: a finalized MultibodyPlant with the arm (used for J_C only; this system
            keeps its own plant context). frame_C: the camera frame.
        controller: one of CONTROLLERS. s_star_final: (n, 2) desired image (for the
            classic laws and pbvs: s* and its depths Z*). Z_star: (n,) depths at the
            desired pose.
    """

    def __init__(self, scenario: Scenario, plant, frame_C, controller: str, s_star_final,
                 Z_star):
        super().__init__()
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
        if scenario.robot is None:
            raise ValueError(f"scenario {scenario.name!r} has no robot section")
        n = len(scenario.mark_ids())
        self._scenario, self._controller = scenario, controller
        self._plant, self._frame_C = plant, frame_C
        self._plant_context = plant.CreateDefaultContext()
        self._s_star_final = np.asarray(s_star_final, dtype=float).reshape(n, 2)
        self._Z_star = np.asarray(Z_star, dtype=float).reshape(n)
        self._K = scenario.camera.intrinsics().K
        self._qdot_max = plant.GetVelocityUpperLimits()
        self._q_min, self._q_max = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        self._inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("features", 2 * n), ("found", n), ("s_star", 2 * n), ("s_star_dot", 2 * n),
            ("rho_star", n), ("depth", n), ("q", plant.num_positions()))}
        self._command = self.DeclareAbstractOutputPort(
            "command", lambda: AbstractValue.Make((np.zeros(6), "")), self._calc_command)
        self._T_c_port = self.DeclareVectorOutputPort(
            "T_c", 6, lambda context, out: out.SetFromVector(self._command.Eval(context)[0]))
        self.DeclareAbstractOutputPort(
            "failure", lambda: AbstractValue.Make(""),
            lambda context, out: out.set_value(self._command.Eval(context)[1]))
        n_q = plant.num_positions()
        self._joint_command = self.DeclareAbstractOutputPort(
            "joint_command", lambda: AbstractValue.Make((np.zeros(n_q), np.zeros(n_q, bool))),
            self._calc_joint_command)
        self.DeclareVectorOutputPort(
            "qdot", n_q, lambda context, out: out.SetFromVector(
                self._joint_command.Eval(context)[0]))
        self.DeclareVectorOutputPort(
            "joint_limit", n_q, lambda context, out: out.SetFromVector(
                self._joint_command.Eval(context)[1].astype(float)))

    def _read(self, context, name):
        return self._inputs[name].Eval(context)

    def _calc_command(self, context, output):
        """(T_c (6,), failure message) of the control law; zero twist on a safe stop."""
        found = self._read(context, "found").astype(bool)
        if not found.all():
            output.set_value((np.zeros(6), ""))  # safe stop: never servo on missing features
            return
        s = self._read(context, "features").reshape(-1, 2)
        ctrl = self._scenario.control
        if self._controller == "pbvs":
            try:
                T_c, _ = pbvs_from_images(s, self._s_star_final, self._K,
                                          self._scenario.reference_indices(),
                                          self._scenario.d_star_estimate_m, ctrl.lambda_per_s)
            except ValueError as error:
                output.set_value((np.zeros(6), f"reconstruction: {error}"))
                return
        elif self._controller == "planned":
            T_c = tracking_law(s, self._read(context, "s_star").reshape(-1, 2),
                               self._read(context, "s_star_dot").reshape(-1, 2),
                               self._read(context, "rho_star"),
                               self._scenario.d_star_estimate_m, self._K, ctrl.lambda_per_s)
        else:
            T_c = ibvs_law(s, self._s_star_final, self._read(context, "depth"), self._Z_star,
                           self._K, ctrl.lambda_per_s, self._controller.removeprefix("ibvs-"))
        output.set_value((np.asarray(T_c, dtype=float), ""))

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
        robot = self._scenario.robot
        qdot, info = joint_velocities(
            J, T_c, q, damping=robot.damping, sigma_threshold=robot.sigma_threshold,
            qdot_max=self._qdot_max, q_min=self._q_min, q_max=self._q_max,
            limit_margin_rad=robot.joint_limit_margin_rad, dt_s=self._scenario.camera.period_s)
        output.set_value((np.asarray(qdot, dtype=float),
                          np.asarray(info["limit_hit"], dtype=bool).copy()))
