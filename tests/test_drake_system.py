"""System tests of the rendered servoing diagram on the built-in `paper` scenario."""

import numpy as np
import pytest

from ivs_drake.drake.run import run_drake
from ivs_drake.scenario import with_overrides

MARK_7 = 6


@pytest.fixture(scope="module")
def fig7(paper):
    return run_drake(paper, mode="rendered", controller="planned", potentials="both")


def test_fig7_rendered_converges(fig7):
    assert fig7.status == "converged", fig7.message
    assert fig7.final_error_px < 1.0
    assert fig7.max_tracking_error_px < 5.0


def test_fig7_every_mark_found_and_mark7_never_hidden(fig7):
    log = fig7.log
    assert np.all(np.isfinite(log["s"]))  # every mark found in every frame
    assert not log["hidden"].any()
    # The label image shows every mark (mark 7 included) at >= 90 % of its expected area.
    assert log["visible_fraction"][:, MARK_7].min() > 0.9
    assert log["visible_fraction"].min() > 0.9


def test_fig7_joint_and_velocity_limits_kept(paper, fig7):
    from ivs_drake.drake.run import _Kinematics

    plant = _Kinematics(paper).plant
    q, qdot = fig7.log["q"], fig7.log["qdot"]
    assert np.all(q > plant.GetPositionLowerLimits()) and np.all(q < plant.GetPositionUpperLimits())
    assert np.all(np.abs(qdot) <= plant.GetVelocityUpperLimits() + 1e-12)
    # The camera ended at the desired pose (rendered features, not the model, drove it).
    assert np.linalg.norm(fig7.log["p_TC"][-1] - paper.X_TD()[:3, 3]) < 3e-3


def test_fig5_plan_stops_with_field_of_view_status(paper):
    run = run_drake(paper, mode="rendered", controller="planned", potentials="none")
    assert run.status == "fov_exit", run.message
    np.testing.assert_array_equal(run.log["T_c"][-1], 0.0)  # safe stop
    np.testing.assert_array_equal(run.log["qdot"][-1], 0.0)


def test_fig6_plan_stops_when_plane1_hides_mark7(paper):
    run = run_drake(paper, mode="rendered", controller="planned", potentials="visibility")
    assert run.status == "occluded", run.message
    assert "[7]" in run.message
    assert run.log["visible_fraction"][-1, MARK_7] < 0.9


def test_ideal_mode_matches_the_ideal_loop(paper):
    from ivs_drake.ideal_loop import run_ideal

    drake_run = run_drake(paper, mode="ideal")
    loop_run = run_ideal(paper)
    assert drake_run.status == loop_run.status == "converged"
    # Same timing law and control law: the same number of frames within the hold time.
    assert abs(len(drake_run.log["t_s"]) - len(loop_run.log["t_s"])) <= 2
    assert drake_run.max_tracking_error_px < 5.0


def test_unreachable_arm_placement_is_refused(paper):
    far = with_overrides(paper, **{"robot.X_WBase.translation_m": [-3.0, 0.0, 0.3]})
    run = run_drake(far, mode="ideal")
    assert run.status == "unreachable" and "initial pose" in run.message
    assert len(run.log["t_s"]) == 0  # nothing moved


def test_plan_outside_joint_margins_is_refused(paper):
    tight = with_overrides(paper, **{"robot.joint_limit_margin_rad": 5.5})
    run = run_drake(tight, mode="ideal")
    assert run.status == "joint_limit", run.message
    assert "at any d* from x0.5 to x2" in run.message  # no scale of the range helps
    assert len(run.log["t_s"]) == 0


def test_bad_arguments(paper):
    with pytest.raises(ValueError, match="mode must be one of"):
        run_drake(paper, mode="dreamt")
    with pytest.raises(ValueError, match="controller must be one of"):
        run_drake(paper, controller="pbvs-magic")
    no_robot = with_overrides(paper, robot=None)
    with pytest.raises(ValueError, match="no robot section"):
        run_drake(no_robot)


def test_dynamic_arm_tracks_the_command_and_converges(paper):
    dynamic = with_overrides(paper, **{"robot.arm_model": "dynamic"})
    run = run_drake(dynamic, mode="ideal")
    assert run.status == "converged", run.message
    assert run.max_tracking_error_px < 5.0
    assert np.linalg.norm(run.log["p_TC"][-1] - paper.X_TD()[:3, 3]) < 3e-3
    # The arm is a real dynamic system: its measured joints differ from a kinematic run's.
    kinematic = run_drake(paper, mode="ideal")
    frames = min(len(run.log["q"]), len(kinematic.log["q"]))
    lag = np.abs(run.log["q"][:frames] - kinematic.log["q"][:frames]).max()
    assert 1e-4 < lag < 0.1


def test_joint_path_check_under_an_uncertain_d_star(paper):
    # d* estimated twice too large (1.0 m for 0.49 m): placed with the estimate, the planned
    # path leaves the arm's reach; at the true scale, which the tracking follows, it does not.
    far = with_overrides(paper, **{"d_star_estimate_m": 1.0})
    alone = run_drake(with_overrides(far, **{"robot.d_star_uncertainty": [1.0, 1.0]}),
                      mode="ideal")
    assert alone.status == "unreachable" and "at the d* estimate" in alone.message
    assert len(alone.log["t_s"]) == 0  # refused before moving
    run = run_drake(far, mode="ideal")  # the default range, x0.5 to x2
    assert run.status == "converged", run.message
    assert any("were d* x1," in warning for warning in run.task.plan.warnings)
    assert np.linalg.norm(run.log["p_TC"][-1] - paper.X_TD()[:3, 3]) < 3e-3
