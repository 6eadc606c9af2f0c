"""The closed loop with an ideal camera (no Drake): the paper's Fig. 7 run succeeds, the
Fig. 5 and Fig. 6 plans fail in execution as they must, classic IBVS fails where stated."""

import numpy as np
import pytest

from ivs_drake.scenario import with_overrides
from ivs_drake.servo.ideal_loop import RUN_STATUSES, run_ideal

MARK_7, P1 = 6, 0  # 0-based indices of the paper's mark 7 and plane 1
FAILURES = set(RUN_STATUSES) - {"converged"}


@pytest.fixture(scope="module")
def fig7(paper):
    return run_ideal(paper, "planned", "both")


def test_fig7_converges_with_every_mark_visible(paper, fig7):
    log = fig7.log
    assert fig7.status == "converged", fig7.message
    assert fig7.final_error_px < 0.5
    assert fig7.max_tracking_error_px < 5.0
    assert not log["hidden"].any()
    assert log["border_margin_px"].min() > 0
    # The true image distance of mark 7 to plane 1 stays above xi (the paper's d_min).
    pair = paper.guarded_pair_indices().index((MARK_7, P1))
    assert log["occlusion_distance_px"][:, pair].min() > paper.planner.xi_px
    # The run lasted the planned path and then held the error for the hold time.
    assert log["t_s"][-1] >= fig7.task.trajectory.duration_s


def test_fig7_camera_ends_at_the_desired_pose(paper, fig7):
    p_end = fig7.log["p_TC"][-1]
    assert np.linalg.norm(p_end - paper.X_TD()[:3, 3]) < 2e-3  # metres


def test_fig5_plan_leaves_the_image_in_execution(paper):
    run = run_ideal(paper, "planned", "none")
    assert run.status == "fov_exit", run.message
    assert np.all(run.log["T_c"][-1] == 0)  # the safe stop commands zero velocity


def test_fig6_plan_lets_plane1_hide_mark7(paper):
    run = run_ideal(paper, "planned", "visibility")
    assert run.status == "occluded", run.message
    assert run.log["hidden"][-1, MARK_7]
    assert run.log["hidden"][-1].sum() == 1


def test_classic_ibvs_with_L_desired_leaves_the_image(paper):
    run = run_ideal(paper, "ibvs-desired")
    assert run.status == "fov_exit", run.message


@pytest.mark.parametrize("controller", ["ibvs-current", "ibvs-mean"])
def test_classic_ibvs_with_current_depths_converges_here(paper, controller):
    """Documented in paper.yaml: with the true current depths these two laws converge
    from this pose; the planned method's advantage here is over L desired."""
    run = run_ideal(paper, controller)
    assert run.status == "converged", run.message


def test_noise_and_wrong_d_star_still_converge(paper):
    # 0.5 px of noise on both s and s* (taught by showing) floors the RMS error near 0.7 px:
    # convergence is judged at 1.5 px.
    scenario = with_overrides(paper, noise_px=0.5, noise_seed=1,
                              d_star_estimate_m=1.3 * paper.d_star_m(),
                              **{"control.converged_error_px": 1.5})
    run = run_ideal(scenario, "planned", "both")
    assert run.status == "converged", run.message
    assert not run.log["hidden"].any()
    assert run.max_tracking_error_px < 10.0


def test_unknown_controller_is_refused(paper):
    with pytest.raises(ValueError, match="controller must be one of"):
        run_ideal(paper, "pbvs-magic")


def test_planned_camera_poses_is_the_loop_of_make_pose(paper):
    """The batch form (Rodrigues on all configurations at once) against one make_pose of
    the validated rotation per configuration; the ground truth of hidden marks against the
    true camera's view at each planned pose."""
    from ivs_drake.core.pose import make_pose, planned_camera_poses
    from ivs_drake.core.rotation import rotation_from_thetau
    from ivs_drake.servo.plan_truth import (
        hidden_along_plan,
        hiding_parts_along_plan,
        outside_along_plan,
    )
    from ivs_drake.servo.true_camera import TrueCamera

    rng = np.random.default_rng(3)
    Y = np.concatenate([rng.normal(scale=0.3, size=(30, 6)), np.zeros((1, 6)),
                        rng.normal(scale=1e-5, size=(3, 6))])  # theta near 0: the series
    Y[:5, 3:] *= 10  # beyond pi: the long way round
    X_TD, d = paper.X_TD(), paper.d_star_m()
    loop = np.array([X_TD @ make_pose(rotation_from_thetau(y[3:]), d * y[:3]) for y in Y])
    assert np.abs(planned_camera_poses(X_TD, Y, d) - loop).max() < 1e-12
    camera = TrueCamera(paper)
    hidden = hidden_along_plan(paper, Y)
    assert np.array_equal(hidden, [camera.view(X).hidden for X in loop])
    assert hidden.any() and not hidden.all()
    assert hidden_along_plan(paper, np.zeros((0, 6))).shape == (0, len(paper.mark_ids()))
    parts = hiding_parts_along_plan(paper, Y)
    assert np.array_equal(parts, [camera.view(X).hidden_by for X in loop])
    w, h = paper.camera.width_px, paper.camera.height_px
    out = outside_along_plan(paper, Y)
    for X, row in zip(loop, out):  # the centre out of [0, w] x [0, h], or behind
        p_CM = (paper.p_TM() - X[:3, 3]) @ X[:3, :3]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = p_CM[:, :2] / p_CM[:, 2:] * 800.0 + (320.0, 240.0)  # fx = fy = 800 px
        inside = (uv[:, 0] >= 0) & (uv[:, 0] <= w) & (uv[:, 1] >= 0) & (uv[:, 1] <= h)
        assert np.array_equal(row, ~(inside & (p_CM[:, 2] > 0)))
    assert out.any() and not out.all()
    with pytest.raises(ValueError, match="Y"):
        planned_camera_poses(X_TD, Y[:, :5], d)
    with pytest.raises(ValueError, match="X_TD"):
        planned_camera_poses(2 * X_TD, Y, d)


def test_the_loop_measures_each_frame_with_that_frames_noise(paper):
    """The no-Drake loop's features are the true camera's exact projections plus the
    noise of their frame, frame_noise(seed, k): the noise Drake's IdealCamera and
    FeatureExtractor draw for the same seed and frame."""
    from ivs_drake.core.pixel_noise import frame_noise
    from ivs_drake.servo.true_camera import TrueCamera

    scenario = with_overrides(paper, noise_px=0.5, noise_seed=3)
    run = run_ideal(scenario, "ibvs-current")
    camera, log, n = TrueCamera(scenario), run.log, len(scenario.mark_ids())
    for k in (0, 1, len(log["s"]) - 1):
        X_TC = np.eye(4)
        X_TC[:3, :3], X_TC[:3, 3] = log["R_TC"][k], log["p_TC"][k]
        residual = log["s"][k] - camera.view(X_TC).uv
        np.testing.assert_allclose(residual, frame_noise(3, k, n, 0.5), atol=1e-9)
