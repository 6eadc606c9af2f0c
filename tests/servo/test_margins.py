"""One definition of each margin for stage one's potentials and the path constraints, and
failures told by their worst violation, judged on the `paper` target against the true
geometry: the planned poses placed at the true d* and projected with the true marks."""

import numpy as np
import pytest

from ivs_drake.core.pose import planned_camera_poses
from ivs_drake.core.potentials import visibility_potential
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.planning import constraint_params, plan_task, status_of

W, H = 640.0, 480.0


def _plan_task(scenario, potentials, method="potential-field"):
    return plan_task(scenario, scenario.desired_image(), scenario.initial_image(), potentials,
                     method=method)


def _true_images(scenario, Y) -> np.ndarray:
    """(N, n, 2): the true marks seen from the configurations Y (N, 6) at the true d*."""
    poses = planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m())
    return np.array([scenario.project_marks(X) for X in poses])


def _true_border(uv) -> np.ndarray:
    """Distance (..., n) of each mark's centre to the nearest border, written out here."""
    return np.min([uv[..., 0], W - uv[..., 0], uv[..., 1], H - uv[..., 1]], axis=0)


def test_the_visibility_wall_stands_at_the_hard_margin():
    inside = [[10.0 + 1e-3, 240.0]]
    V, grad = visibility_potential(inside, W, H, 40.0, margin_px=10.0)
    assert np.isfinite(V) and V > 5.0 and grad[0, 0] < 0  # steep, pushing inward
    for u in (10.0, 9.9, 0.5):  # within the margin, though in the image: the wall
        V, grad = visibility_potential([[u, 240.0]], W, H, 40.0, margin_px=10.0)
        assert V == np.inf and np.isnan(grad).all()
    assert visibility_potential([[40.0, 240.0]], W, H, 40.0, margin_px=10.0)[0] == 0.0
    # between the wall and alpha, phi(delta - margin; alpha - margin)
    V = visibility_potential([[25.0, 240.0]], W, H, 40.0, margin_px=10.0)[0]
    assert V == pytest.approx(-(0.5**2) * np.log(0.5))
    with pytest.raises(ValueError, match="alpha_px must be > margin_px"):
        visibility_potential(inside, W, H, 10.0, margin_px=10.0)


def test_a_path_through_the_influence_zone_is_never_refused_for_the_margin(paper):
    # A border margin of 20 px, above the 15.5 px the paper's visibility-only path came
    # within: stage one's wall moves with it, and the path the check judges keeps every
    # mark >= 20 px inside, by the true geometry too; it is refused for the occlusion it
    # was always going to show, never for the border.
    scenario = with_overrides(paper, **{"planner.constraints.border_margin_px": 20.0})
    plan = _plan_task(scenario, "visibility").plan
    np.testing.assert_array_equal(plan.Y[-1], 0.0)
    assert plan.check.worst["border"] is None and plan.check.margins["border"] > 0
    dense = _constraints(scenario, plan).densify(plan.Y)
    truth = _true_border(_true_images(scenario, dense))
    assert truth.min() > 20.0 - 1e-6
    assert truth.min() < 40.0  # it did enter the visibility potential's influence zone
    assert plan.status == "occluded" and plan.ok


def test_a_path_into_the_margin_but_in_the_image_is_border_margin_not_fov_exit(paper):
    # The straight line of Fig. 5 (attraction only), cut where its marks first come within
    # 5 px of the border (by the true projection): in the image, inside the margin.
    plan = _plan_task(paper, "none").plan
    margins = _true_border(_true_images(paper, plan.Y)).min(axis=1)
    cut = int(np.argmax(margins < 5.0))
    assert 0 < margins[cut] < 10.0
    constraints = _constraints(paper, plan)
    part = constraints.check_path(plan.Y[:cut + 1])
    assert part.worst["border"] is not None and 0 < part.worst["border"].value < 10.0
    assert status_of(part, "border") == "border_margin"
    assert "px from the image border" in part.violations["border"]
    assert status_of(constraints.check_path(plan.Y), "border") == "fov_exit"  # the whole


def test_the_failure_names_the_worst_mark_and_value(paper):
    # Fig. 5 leaves the image by about 60 px; the message says so (the worst), not the
    # 9.7 px of the first crossing. Truth: the dense samples projected with the true marks.
    task = _plan_task(paper, "none")
    plan, check = task.plan, task.plan.check
    dense = _constraints(paper, plan).densify(plan.Y)
    border = _true_border(_true_images(paper, dense))
    k, j = np.unravel_index(np.argmin(border), border.shape)
    worst = check.worst["border"]
    assert worst.mark == j and worst.value == pytest.approx(border[k, j], abs=1e-4)
    assert worst.where == pytest.approx(k / (len(dense) - 1))
    assert worst.first < worst.where
    assert worst.value < -50.0 and worst.threshold == pytest.approx(10.0)
    assert worst.slack == pytest.approx(check.smallest["border"] - 10.0)  # the record's
    mark_id = paper.mark_ids()[j]
    assert f"border: mark {mark_id} {-border[k, j]:.1f} px outside the image" in plan.message
    assert plan.status == "fov_exit"


def test_fig6_is_told_by_the_deepest_entry_into_p1s_hull(paper):
    from ivs_drake.core.polygon import signed_distance_to_hull

    plan = _plan_task(paper, "visibility").plan
    dense = _constraints(paper, plan).densify(plan.Y)
    uv = _true_images(paper, dense)
    p1 = paper.part_points()[0]
    seven = list(paper.mark_ids()).index(7)
    delta = np.array([signed_distance_to_hull(img[seven], img[list(p1)])[0] for img in uv])
    worst = plan.check.worst["occlusion"]
    assert worst.mark == seven and worst.part == 0 and worst.outside
    assert worst.value == pytest.approx(delta.min(), abs=1e-3) and delta.min() < -5.0
    assert f"occlusion: mark 7 {-delta.min():.1f} px inside P1's hull" in plan.message
    assert plan.status == "occluded"


def _constraints(scenario, plan):
    from ivs_drake.core.path_constraints import PathConstraints
    from ivs_drake.core.prediction import Y_of
    from ivs_drake.core.reconstruction import reconstruct

    K = scenario.camera.intrinsics().K
    recon = reconstruct(scenario.desired_image(), scenario.initial_image(), K,
                        plane_idx=scenario.reference_indices())
    params = constraint_params(scenario, "both", [tuple(p) for p in plan.guarded_pairs])
    return PathConstraints(recon, K, params, Y_of(recon))
