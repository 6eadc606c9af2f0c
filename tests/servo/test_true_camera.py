"""The ground-truth camera on views where marks are behind it or outside the image."""

import numpy as np

from ivs_drake.core.pose import look_at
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
