"""Planar targets without an arm (the no-Drake loop) and a task already at its goal.

Ground truth: the plate and the poses of tests/planar_cases.py (the true X_DC of the
scenario), never the reconstruction under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from planar_cases import SQUARE_4, GRID_3x3, planar_scenario, pose_data

from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.planning import plan_task, reconstruct_task


def _angle_deg(R_a, R_b) -> float:
    return float(np.degrees(np.linalg.norm(thetau_from_rotation(R_a.T @ R_b))))


@pytest.mark.parametrize("points", [SQUARE_4, GRID_3x3], ids=["square", "grid"])
def test_without_arm_an_ambiguous_plane_is_said_and_the_normal_prior_fixes_it(points):
    scenario = planar_scenario(points)
    run = run_ideal(scenario, "planned")
    assert run.status == "reconstruction_ambiguous"
    assert "reconstruction.n_star_prior" in run.message and len(run.log["t_s"]) == 0
    fixed = planar_scenario(points, reconstruction={"n_star_prior": [0.1, -0.1, 1.0]})
    task = plan_task(fixed, fixed.desired_image(), fixed.initial_image())
    assert task.recon.chosen_by == "normal prior"
    assert _angle_deg(task.recon.R_DC, fixed.X_DC_initial()[:3, :3]) < 1e-6
    run = run_ideal(fixed, "planned")
    assert run.status == "converged", run.message
    assert not np.any(run.log["hidden"])


@pytest.mark.parametrize("points", [SQUARE_4, GRID_3x3], ids=["square", "grid"])
def test_the_arm_displacement_chooses_the_true_motion(points):
    """A displacement measured with a 2 deg mount error (rotation and translation turned)
    picks the decomposition of the true motion; a wrong normal prior does not override it."""
    scenario = planar_scenario(points, reconstruction={"n_star_prior": [0.9, 0.0, 0.44]})
    X_DC = scenario.X_DC_initial()
    error = rotation_from_thetau(np.radians(2.0) * np.array([0.6, -0.8, 0.0]))
    measured = X_DC.copy()
    measured[:3, :3] = X_DC[:3, :3] @ error
    measured[:3, 3] = error @ X_DC[:3, 3] * 1.3  # an arm knows metres, the images d*-units
    recon, failure = reconstruct_task(scenario, scenario.desired_image(),
                                      scenario.initial_image(), measured)
    assert failure is None and recon.chosen_by == "arm"
    assert _angle_deg(recon.R_DC, X_DC[:3, :3]) < 1e-6
    assert np.allclose(recon.t * scenario.d_star_m(), X_DC[:3, 3], atol=1e-6)
    assert np.allclose(recon.n_star, scenario.n_star_D(), atol=1e-6)


def test_a_task_at_its_goal_converges_at_once():
    """Initial pose = desired pose: nothing to reconstruct or plan; the planned law holds s*
    and converges after the hold, like a classic law (both end in the same frame)."""
    scenario = planar_scenario(SQUARE_4)
    at_goal = with_overrides(scenario, **{f"poses.X_TC_initial.{k}": v for k, v in
                                          pose_data(scenario.X_TD()).items()})
    task = plan_task(at_goal, at_goal.desired_image(), at_goal.initial_image())
    assert task.plan.ok and task.plan.iterations == 0 and task.recon.chosen_by == "at rest"
    hold = round(at_goal.control.converged_hold_s / at_goal.camera.period_s)
    frames = {}
    for law in ("planned", "ibvs-current"):
        run = run_ideal(at_goal, law)
        assert run.status == "converged", run.message
        frames[law] = len(run.log["t_s"])
    assert frames["planned"] == frames["ibvs-current"] <= hold + 1
