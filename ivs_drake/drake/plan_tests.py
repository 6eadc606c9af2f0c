"""What the arm checks of a plan in a Drake run (phase b, docs/method.md sec. 9 and 10.3).

The planner (:func:`ivs_drake.servo.planning.plan_task`) knows the images only; the arm adds
what a robot knows of itself and of its cell. :func:`arm_plan_tests` gives the planner,
once the reconstruction is made, its two tests:

- ``reachable(Y, Y_start)``: the configurations the global stage may search, by the workcell
  check (:class:`.workcell_check.WorkcellCheck`: reach, limits and the elbow's bend by the
  closed-form inverse kinematics, collisions, lines of sight);
- ``accept(Y)``: a planned path's verdict, the joint-path check over the d* range
  (:func:`.joint_path_check.joint_path_verdict`) and then the workcell check of the
  whole path (collision, occluded).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core.camera import pixels_to_normalized
from ..core.reconstruction import Reconstruction
from ..scenario import Scenario
from .arm import ArmKinematics
from .collision_model import collision_checker
from .joint_path_check import joint_path_verdict
from .workcell_check import WorkcellCheck


def reconstructed_marks_D(recon: Reconstruction, K) -> np.ndarray:
    """(n, 3) the marks X_j / d* = rho*_j m*_j in D (eqs. 15-16) of a reconstruction."""
    m_star = np.column_stack([pixels_to_normalized(recon.uv_star, K),
                              np.ones(len(recon.uv_star))])
    return recon.rho_star[:, None] * m_star


def arm_plan_tests(scenario: Scenario, kin: ArmKinematics, q_initial, X_WC_initial,
                   X_DC_measured=None, on_verdict: Callable | None = None):
    """callable(recon) -> (accept, reachable) for :func:`~ivs_drake.servo.planning.plan_task`
    (module docstring): the arm at the joints q_initial (6,), its camera at X_WC_initial
    (4, 4) in W; X_DC_measured (4, 4, optional): the camera displacement the arm measures
    between the taught and the first joint readings (it bounds d*,
    :meth:`.workcell_check.WorkcellCheck.d_star_window`). on_verdict(Y, verdict), if
    given, sees every verdict of ``accept``."""
    robot, d_est = scenario.robot, scenario.d_star_estimate_m
    checker = collision_checker(scenario, scenario.workcell.planning_clearance_m)
    K = scenario.camera.intrinsics().K

    def tests(recon: Reconstruction):
        cell = WorkcellCheck(scenario, kin, q_initial, X_WC_initial,
                             reconstructed_marks_D(recon, K),
                             None if X_DC_measured is None else X_DC_measured[:3, 3],
                             checker=checker)

        def accept(Y):
            verdict = joint_path_verdict(kin, robot, d_est, Y, X_WC_initial, q_initial)
            if verdict is None or verdict[0] in ("ok", "weak"):
                verdict = cell.path_verdict(Y, Y[0]) or verdict
            if on_verdict is not None:
                on_verdict(Y, verdict)
            return verdict

        return accept, cell.configurations_ok

    return tests
