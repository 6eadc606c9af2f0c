"""The canonical hard cases (built-in scenarios rotation170 and large_motion), ideal loop: the
planned method converges with every mark visible, each classic IBVS law fails."""

import numpy as np
import pytest

from ivs_drake.scenario import load_scenario
from ivs_drake.servo.ideal_loop import RUN_STATUSES, run_ideal

FAILURES = {"fov_exit", "occluded", "diverged", "timeout"}
HARD_CASES = ("rotation170", "large_motion")
assert FAILURES < set(RUN_STATUSES)


@pytest.fixture(scope="module", params=HARD_CASES)
def scenario(request):
    return load_scenario(request.param)


def test_the_cases_are_hard(scenario):
    """As stated in the YAML headers: a rotation >= 125 deg, mostly about the optical axis."""
    X_DC = scenario.X_DC_initial()
    cos_theta = (np.trace(X_DC[:3, :3]) - 1) / 2
    assert np.degrees(np.arccos(cos_theta)) > 120
    # Rotation about D's optical axis: the image x axis of C against D's, in D's image plane.
    roll = np.degrees(abs(np.arctan2(X_DC[1, 0], X_DC[0, 0])))
    assert roll > 110
    distance = np.linalg.norm(X_DC[:3, 3])
    assert (0.02 < distance < 0.05) if scenario.name == "rotation170" else distance > 0.3


def test_planned_converges_with_every_mark_visible(scenario):
    run = run_ideal(scenario, "planned", "both")
    log = run.log
    assert run.status == "converged", run.message
    assert run.final_error_px < scenario.control.converged_error_px
    assert not log["hidden"].any()
    assert log["border_margin_px"].min() > 0
    assert np.nanmin(log["occlusion_distance_px"]) > scenario.planner.xi_px
    assert run.max_tracking_error_px < 5.0
    assert np.linalg.norm(log["p_TC"][-1] - scenario.X_TD()[:3, 3]) < 2e-3


@pytest.mark.parametrize("controller", ["ibvs-current", "ibvs-desired", "ibvs-mean"])
def test_classic_ibvs_fails(scenario, controller):
    run = run_ideal(scenario, controller)
    assert run.status in FAILURES, run.message
