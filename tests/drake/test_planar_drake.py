"""Planar targets in the Drake diagram: the arm's measured displacement tells the two
decompositions of the homography apart (docs/method.md sec. 4, "Planar targets").

Ground truth: the scenario's true X_DC and the marks' ray-cast visibility, never the
reconstruction under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from planar_cases import SQUARE_4, GRID_3x3, planar_scenario, pose_data

from ivs_drake.core.rotation import thetau_from_rotation
from ivs_drake.drake.run import run_drake
from ivs_drake.report.metrics import run_metrics
from ivs_drake.scenario import with_overrides


def _run_checked(scenario, mode):
    run = run_drake(scenario, mode=mode, controller="planned")
    assert run.status == "converged", run.message
    assert np.all(np.isfinite(run.log["s"])) and not run.log["hidden"].any()
    metrics = run_metrics(run, scenario, mode=mode, potentials="both", controller="planned")
    return run, metrics


@pytest.mark.parametrize("points", [SQUARE_4, GRID_3x3], ids=["square", "grid"])
def test_planar_target_converges_with_the_arm_choosing(points):
    scenario = planar_scenario(points)  # the images alone leave this pose ambiguous
    run, metrics = _run_checked(scenario, "ideal")
    assert metrics["plan"]["reconstruction"]["chosen_by"] == "arm"
    R_error = run.task.recon.R_DC.T @ scenario.X_DC_initial()[:3, :3]
    assert np.degrees(np.linalg.norm(thetau_from_rotation(R_error))) < 1e-3
    assert metrics["run"]["final_translation_error_m"] < 1e-3


def test_the_arm_decides_despite_a_mount_error():
    """A 1.5 deg hand-eye error (the true camera turned on the flange): the displacement the
    arm measures is off by it, and still chooses the true motion."""
    scenario = planar_scenario(SQUARE_4, truth={"mount_thetau_rad": [0.02, -0.015, 0.01]})
    _, metrics = _run_checked(scenario, "ideal")
    assert metrics["plan"]["reconstruction"]["chosen_by"] == "arm"


def test_a_task_at_its_goal_converges_at_once_in_drake():
    scenario = planar_scenario(SQUARE_4)
    at_goal = with_overrides(scenario, **{f"poses.X_TC_initial.{k}": v for k, v in
                                          pose_data(scenario.X_TD()).items()})
    hold = round(at_goal.control.converged_hold_s / at_goal.camera.period_s)
    for law in ("planned", "ibvs-current"):
        run = run_drake(at_goal, mode="ideal", controller=law)
        assert run.status == "converged", run.message
        assert len(run.log["t_s"]) <= hold + 1


@pytest.mark.slow
def test_planar_grid_rendered_converges():
    scenario = planar_scenario(GRID_3x3)
    _, metrics = _run_checked(scenario, "rendered")
    assert metrics["plan"]["reconstruction"]["chosen_by"] == "arm"
    assert metrics["run"]["final_error_px"] < scenario.control.converged_error_px


def test_pbvs_on_a_planar_target_uses_the_arm_displacement():
    """PBVS reconstructs at every frame; on a plane the arm's displacement chooses the
    motion, as for the plan: it converges to the true desired pose."""
    scenario = planar_scenario(SQUARE_4)
    run = run_drake(scenario, mode="ideal", controller="pbvs")
    assert run.status == "converged", run.message
    assert np.linalg.norm(run.log["p_TC"][-1] - scenario.X_TD()[:3, 3]) < 1e-3
