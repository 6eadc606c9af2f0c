"""Stage one alone (the paper's potential field, ``method="potential-field"``) on a target
that is not the paper's (benchmarks/four_plates.yaml: 14 marks on four plates), from its
own initial pose and from two of the campaign sampler's seeded poses around it: the paper's
three behaviours (Fig. 5-7), judged by the ground truth of the planned poses placed with
the true d* (projection through the scenario's camera, ray casting against the plates)."""

from pathlib import Path

import numpy as np
import pytest

from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
from ivs_drake.core.pose import planned_camera_poses
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.plan_truth import hiding_parts_along_plan
from ivs_drake.servo.planning import plan_task

FOUR_PLATES = Path(__file__).resolve().parents[2] / "benchmarks" / "four_plates.yaml"
RANGES = PoseRanges(radius_m=0.03, tilt_deg=3.0, roll_deg=10.0)


@pytest.fixture(scope="module")
def base():
    return load_scenario(FOUR_PLATES)


def _plan(scenario, potentials):
    return plan_task(scenario, scenario.desired_image(), scenario.initial_image(), potentials,
                     method="potential-field").plan


def _truth(scenario, plan):
    """(reached Y = 0, a mark's centre out of the image at some planned pose, the part
    hiding each mark at each pose (N, n), -1 for none)."""
    poses = planned_camera_poses(scenario.X_TD(), plan.Y, scenario.d_star_m())
    w, h = scenario.camera.width_px, scenario.camera.height_px
    out = False
    for X_TC in poses:
        in_front = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, 2] > 0
        uv = scenario.project_marks(X_TC)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] <= w) & (uv[:, 1] >= 0) & (uv[:, 1] <= h)
        out |= not (in_front & inside).all()
    reached = len(plan.Y) > 0 and not np.any(plan.Y[-1])
    return reached, out, hiding_parts_along_plan(scenario, plan.Y)


@pytest.mark.parametrize("trial", [None, 0, 2])
def test_the_paper_behaviours_on_four_plates(base, trial):
    """none leaves the image; visibility alone lets another plate hide a guarded mark (P1
    hides it: status occluded); both reaches the goal with every mark in the image and none
    hidden. None: the scenario's own initial pose; else a sampler pose (seed 0)."""
    scenario = base if trial is None else trial_scenario(base, 0, trial, RANGES)[0]
    own = scenario.mark_part_index()

    plan = _plan(scenario, "none")
    reached, out, _ = _truth(scenario, plan)
    assert reached and out and plan.status == "fov_exit"

    plan = _plan(scenario, "visibility")
    reached, out, parts = _truth(scenario, plan)
    by_other = (parts >= 0) & (parts != own)
    assert reached and not out and plan.status == "occluded"
    assert by_other.any() and set(parts[by_other]) == {scenario.reference_part_index()}

    plan = _plan(scenario, "both")
    reached, out, parts = _truth(scenario, plan)
    assert plan.status == "converged" and reached and not out and not (parts >= 0).any()
