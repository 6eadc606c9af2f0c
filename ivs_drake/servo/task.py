"""What both servo loops take from a scenario: the control law and the supervisor of a task.

The ideal loop (:func:`ivs_drake.servo.ideal_loop.run_ideal`) and the Drake run
(:func:`ivs_drake.drake.run.run_drake`) build these two the same way, here.
"""

from __future__ import annotations

import numpy as np

from ..core.servo_law import ServoLaw
from ..scenario import Scenario
from .supervisor import Supervisor


def servo_law(scenario: Scenario, controller: str, s_goal, Z_goal) -> ServoLaw:
    """The law ``controller`` (ivs_drake.scenario.choices.CONTROLLERS) with the scenario's gain, model
    intrinsics, d* estimate and reference plane, to the goal image s_goal (n, 2, pixels)
    whose true depths are Z_goal (n,, metres; used by classic IBVS only)."""
    return ServoLaw(controller, scenario.camera.intrinsics().K, scenario.control.lambda_per_s,
                    scenario.d_star_estimate_m, np.asarray(s_goal, dtype=float),
                    np.asarray(Z_goal, dtype=float),
                    tuple(int(i) for i in scenario.reference_indices()))


def supervisor(scenario: Scenario, s_goal, path_duration_s: float,
               distance0_m: float) -> Supervisor:
    """The run's :class:`Supervisor`: the scenario's convergence test, timeout, divergence
    distance (divergence_factor times distance0_m, the camera's initial distance to the
    target origin) and video period, for the goal image s_goal (n, 2) and a planned path
    ending at path_duration_s (0 without one); with an arm (scenario.robot), its collision
    clearance robot.collision_clearance_m."""
    robot = scenario.robot
    return Supervisor.for_task(scenario.control, scenario.camera, scenario.occluder_names(),
                               s_goal, path_duration_s, distance0_m,
                               None if robot is None else robot.collision_clearance_m)
