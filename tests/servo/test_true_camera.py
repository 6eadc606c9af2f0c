"""The ground-truth camera on views where marks are behind it or outside the image."""

import numpy as np
import pytest

from ivs_drake.core.camera import border_margin, project
from ivs_drake.core.pose import invert_pose, look_at, transform_points
from ivs_drake.core.potentials import occlusion_distances
from ivs_drake.core.raycast import Plate, hidden_marks
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.true_camera import TrueCamera


def test_camera_looking_away_sees_nothing_and_does_not_raise():
    scenario = load_scenario("paper")
    p_TM = scenario.p_TM()
    X_TC = look_at([0.0, 0.0, -0.5], [0.0, 0.0, -1.5])  # facing away from the target
    view = TrueCamera(scenario).view(X_TC)
    assert np.all(view.depth < 0) and not view.found.any()
    assert np.all(np.isnan(view.uv)) and np.all(view.margin_px == -np.inf)
    assert view.uv.shape == (len(p_TM), 2)


def test_desired_view_matches_the_scenario_projection():
    scenario = load_scenario("paper")
    view = TrueCamera(scenario).view(scenario.X_TD())
    np.testing.assert_allclose(view.uv, scenario.desired_image(), atol=1e-12)
    assert view.found.all() and view.margin_px.min() > scenario.planner.alpha_px
    assert view.view_angle_deg < 90.0


def _views_compared(scenario, poses):
    """Each pose's view against the validated public functions it stands for."""
    camera = TrueCamera(scenario)
    plates = [Plate(name, vertices, normal) for name, (vertices, normal)
              in zip(scenario.part_names(), scenario.plates())]
    p_TM, K = scenario.p_TM(), scenario.true_intrinsics().K
    pairs, parts = scenario.guarded_pair_indices(), scenario.part_points()
    normals = np.array([plates[k].normal for k in scenario.mark_part_index()])
    counts = {"hidden": 0, "behind": 0, "outside": 0}
    for X_TC in poses:
        view = camera.view(X_TC)
        X = X_TC @ scenario.X_CC_true()
        p_CM = transform_points(invert_pose(X), p_TM)
        front = p_CM[:, 2] > 0
        hidden, hidden_by = hidden_marks(X[:3, 3], p_TM, scenario.mark_part_index(), plates)
        np.testing.assert_array_equal(view.hidden, hidden)
        np.testing.assert_array_equal(view.hidden_by, hidden_by)
        np.testing.assert_allclose(view.depth, p_CM[:, 2], rtol=0, atol=1e-12)
        assert np.array_equal(np.isnan(view.uv).any(axis=1), ~front)
        ray = X[:3, 3] - p_TM
        cos = np.einsum("ij,ij->i", ray, normals) / np.linalg.norm(ray, axis=1)
        np.testing.assert_allclose(view.view_cos, cos, rtol=0, atol=1e-12)
        assert view.view_angle_deg == pytest.approx(np.degrees(np.arccos(cos)).max(), abs=1e-9)
        if front.any():
            uv = project(p_CM[front], K)
            np.testing.assert_allclose(view.uv[front], uv, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(view.margin_px[front],
                                       border_margin(uv, *camera.size), rtol=1e-12, atol=1e-9)
        assert np.all(view.margin_px[~front] == -np.inf)
        if front.all():
            np.testing.assert_allclose(view.occlusion_distance_px,
                                       occlusion_distances(view.uv, pairs, parts), atol=1e-9)
        counts["hidden"] += hidden.sum()
        counts["behind"] += (~front).sum()
        counts["outside"] += (view.margin_px[front] < 0).sum()
    return counts


def test_view_is_the_validated_functions_it_stands_for():
    """The view's unchecked kernels (validated once at construction) give what the public,
    validated functions give, on poses where marks are hidden, outside or behind."""
    rng = np.random.default_rng(5)
    counts = {"hidden": 0, "behind": 0, "outside": 0}
    for name in ("paper", "large_motion"):
        scenario = load_scenario(name)
        centre = scenario.p_TM().mean(axis=0)
        poses = [scenario.X_TD(), scenario.X_TC_initial()]
        for _ in range(60):
            eye = centre + rng.uniform([-0.8, -0.8, -1.0], [0.8, 0.8, 1.0])
            target = centre + rng.uniform(-0.3, 0.3, 3)
            if rng.uniform() < 0.3:  # looking past the target: marks behind the camera
                target = eye + rng.normal(size=3)
            if np.linalg.norm(target - eye) > 0.05:
                poses.append(look_at(eye, target, roll_rad=rng.uniform(-np.pi, np.pi)))
        for key, value in _views_compared(scenario, poses).items():
            counts[key] += value
    assert min(counts.values()) > 20, counts


def test_view_rejects_a_bad_pose():
    camera = TrueCamera(load_scenario("paper"))
    with pytest.raises(ValueError, match="X_TC must have shape"):
        camera.view(np.eye(3))
    with pytest.raises(ValueError, match="X_TC contains NaN"):
        camera.view(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="not a rotation matrix"):
        camera.view(np.diag([1.0, 1.0, -1.0, 1.0]))


def test_exact_camera_is_shared_and_its_views_are_exact_projections():
    """exact_camera: one object per scenario, whose views are the pinhole projections of
    the marks (no draw even with the scenario's pixel noise: the loops add it)."""
    from dataclasses import replace

    from ivs_drake.servo.true_camera import exact_camera

    scenario = replace(load_scenario("paper"), noise_px=0.5)
    exact = exact_camera(scenario)
    assert exact is exact_camera(scenario)
    X_TC = scenario.X_TC_initial()
    p_CM = transform_points(invert_pose(X_TC @ scenario.X_CC_true()), scenario.p_TM())
    projected = project(p_CM, scenario.true_intrinsics().K)
    assert np.allclose(exact.view(X_TC).uv, projected, atol=1e-9)
    assert np.array_equal(exact.view(X_TC).uv, exact.view(X_TC).uv)
