"""System tests of the rendered servoing diagram on the built-in `paper` scenario."""

import re

import numpy as np
import pytest

from ivs_drake.drake.joint_path_check import is_d_star_finding
from ivs_drake.drake.run import run_drake
from ivs_drake.report.metrics import run_metrics
from ivs_drake.scenario import with_overrides

pytestmark = pytest.mark.slow  # rendered closed-loop runs

MARK_7 = 6


@pytest.fixture(scope="module")
def fig7(paper):
    # With the label image: the pixel-exact ground truth of occlusion is logged.
    labelled = with_overrides(paper, **{"truth.label_image": True})
    return run_drake(labelled, mode="rendered", controller="planned", potentials="both")


def test_fig7_rendered_converges(fig7):
    assert fig7.status == "converged", fig7.message
    assert fig7.final_error_px < 1.0
    assert fig7.max_tracking_error_px < 5.0


def test_fig7_every_mark_found_and_mark7_never_hidden(paper, fig7):
    log = fig7.log
    assert np.all(np.isfinite(log["s"]))  # every mark found in every frame
    assert not log["hidden"].any()
    # The label image shows every mark (mark 7 included) at >= 90 % of its expected area.
    assert log["visible_fraction"][:, MARK_7].min() > 0.9
    assert log["visible_fraction"].min() > 0.9
    metrics = run_metrics(fig7, paper, mode="rendered", potentials="both", controller="planned")
    assert metrics["occlusion_truth"] == "label_image"


def test_fig7_joint_and_velocity_limits_kept(paper, fig7):
    from ivs_drake.drake.arm import ArmKinematics

    plant = ArmKinematics().plant
    q, qdot = fig7.log["q"], fig7.log["qdot"]
    assert np.all(q > plant.GetPositionLowerLimits()) and np.all(q < plant.GetPositionUpperLimits())
    assert np.all(np.abs(qdot) <= plant.GetVelocityUpperLimits() + 1e-12)
    # The camera ended at the desired pose (rendered features, not the model, drove it).
    assert np.linalg.norm(fig7.log["p_TC"][-1] - paper.X_TD()[:3, 3]) < 3e-3


def test_fig7_rendered_with_the_dynamic_arm(paper):
    # The rendered Fig. 7 on the realistic arm (gravity, inverse-dynamics joint control,
    # the UR5e's torque limits): the camera, controller and ground truth read the measured q.
    run = run_drake(with_overrides(paper, **{"robot.arm_model": "dynamic"}), mode="rendered")
    assert run.status == "converged", run.message
    assert np.all(np.isfinite(run.log["s"]))  # every mark found in every frame
    assert not run.log["hidden"].any()
    assert run.final_error_px < 1.0
    assert run.max_tracking_error_px < 5.0


def test_fig7_rendered_with_the_gl_renderer(paper, x_display):
    """truth.renderer gl (RenderEngineGl on an X display): the same task converges, every
    mark found and fully visible (its label image) in every frame."""
    gl = with_overrides(paper, **{"truth.renderer": "gl", "truth.label_image": True})
    run = run_drake(gl, mode="rendered", controller="planned", potentials="both")
    assert run.status == "converged", run.message
    assert np.all(np.isfinite(run.log["s"]))  # every mark found in every frame
    assert not run.log["hidden"].any() and run.log["visible_fraction"].min() > 0.9
    assert run.final_error_px < 1.0
    assert run.max_tracking_error_px < 5.0


def test_fig5_plan_stops_with_field_of_view_status(paper):
    run = run_drake(paper, mode="rendered", controller="planned", potentials="none")
    assert run.status == "fov_exit", run.message
    np.testing.assert_array_equal(run.log["T_c"][-1], 0.0)  # safe stop
    np.testing.assert_array_equal(run.log["qdot"][-1], 0.0)


@pytest.mark.parametrize("label_image", [False, True])
def test_fig6_plan_stops_when_plane1_hides_mark7(paper, label_image):
    # Either ground truth sees plane 1 hide mark 7: the ray cast of its centre (default)
    # or the label image (less than half of its area shows).
    scenario = with_overrides(paper, **{"truth.label_image": label_image})
    run = run_drake(scenario, mode="rendered", controller="planned", potentials="visibility")
    assert run.status == "occluded", run.message
    assert "[7]" in run.message
    assert run.log["hidden"][-1, MARK_7]
    if label_image:
        assert run.log["visible_fraction"][-1, MARK_7] < 0.5
    else:
        assert run.log["visible_fraction"].size == 0  # no label image was rendered


def test_ideal_mode_matches_the_ideal_loop(paper):
    from ivs_drake.servo.ideal_loop import run_ideal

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
    # The residual, readable: a base 3 m away leaves the UR5e (reach 0.85 m) over 1 m short.
    short_mm = re.search(r"it lies ([\d.]+) mm beyond the arm's reach", run.message)
    assert short_mm and float(short_mm.group(1)) > 1000.0, run.message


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


def _joint_gap(run_a, run_b):
    """Largest |q_a - q_b| (rad) per joint over the frames both runs logged."""
    frames = min(len(run_a.log["q"]), len(run_b.log["q"]))
    return np.abs(np.asarray(run_a.log["q"][:frames]) - run_b.log["q"][:frames]).max(axis=0)


def test_dynamic_arm_tracks_the_command_and_converges(paper):
    dynamic = with_overrides(paper, **{"robot.arm_model": "dynamic"})
    run = run_drake(dynamic, mode="ideal")
    assert run.status == "converged", run.message
    assert run.max_tracking_error_px < 5.0
    assert np.linalg.norm(run.log["p_TC"][-1] - paper.X_TD()[:3, 3]) < 3e-3
    # The arm is a real dynamic system: its measured joints lag a kinematic run's (about
    # 0.3 mrad at these gains: the held command jumps every video period).
    kinematic = run_drake(paper, mode="ideal")
    lag = _joint_gap(run, kinematic).max()
    assert 1e-4 < lag < 0.01
    # Gravity acts on it: a joint controller whose model has no gravity lets the shoulder
    # sag (by about 5 mrad in the first frames, ~M^-1 tau_g / kp); the image feedback
    # still brings the camera home, with a larger tracking error.
    sagging = run_drake(with_overrides(dynamic, **{"robot.gravity_compensation": False}),
                        mode="ideal")
    assert sagging.status == "converged", sagging.message
    assert _joint_gap(sagging, run)[1] > 2e-3  # the shoulder lift joint
    assert sagging.max_tracking_error_px > run.max_tracking_error_px + 1.0


def _arm_at_rest(scenario, q0, qdot_command, duration_s=1.0):
    """The dynamic arm alone (make_station + add_arm_drive) started at rest at q0 under a
    constant joint-velocity command: (q (steps, 6) and the applied torques (steps, 6) after
    every plant step, the gravity generalized forces at the end)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from ivs_drake.drake.station import add_arm_drive, make_station, set_arm_positions

    builder = DiagramBuilder()
    station = make_station(builder, scenario)
    command = builder.AddSystem(ConstantVectorSource(np.asarray(qdot_command, float)))
    drive = add_arm_drive(builder, station, command.get_output_port(), scenario.robot)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    set_arm_positions(station, drive, context, q0)
    step = scenario.robot.plant_time_step_s
    plant_context = station.plant.GetMyContextFromRoot(context)
    q_context = drive.q.get_system().GetMyContextFromRoot(context)
    qs, taus = [], []
    for k in range(1, round(duration_s / step) + 1):
        simulator.AdvanceTo(k * step)
        qs.append(drive.q.Eval(q_context).copy())
        taus.append(drive.tau.Eval(plant_context).copy())
    return np.array(qs), np.array(taus), station.plant.CalcGravityGeneralizedForces(
        plant_context)


def test_dynamic_arm_holds_against_gravity_within_its_torque_limits(paper):
    dynamic = with_overrides(paper, **{"robot.arm_model": "dynamic"})
    q0 = np.array(paper.robot.q_seed_rad)
    # At rest the controller holds the arm against gravity: its torques are the gravity
    # torques (tens of N m at the shoulder), and the arm does not move.
    q, tau, tau_g = _arm_at_rest(dynamic, q0, np.zeros(6))
    np.testing.assert_allclose(q, np.broadcast_to(q0, q.shape), atol=1e-6)
    np.testing.assert_allclose(tau[-1], -tau_g, atol=1e-3)
    assert abs(tau[-1][1]) > 20.0  # the shoulder lift joint carries the arm
    # Without gravity in the controller's model, the same torques are missing: it sags.
    q, _, _ = _arm_at_rest(with_overrides(dynamic, **{"robot.gravity_compensation": False}),
                           q0, np.zeros(6))
    assert abs(q[-1, 1] - q0[1]) > 2e-3
    # A command no real arm follows at once (3 rad/s on every joint from rest) saturates
    # the actuators at the UR5e's limits (150 N m base/shoulder/elbow, 28 N m wrists) and
    # never beyond them, so the arm lags the command.
    limits = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
    q, tau, _ = _arm_at_rest(dynamic, q0, np.full(6, 3.0), duration_s=0.2)
    assert np.all(np.abs(tau) <= limits + 1e-9)
    assert np.isclose(np.abs(tau[:, 2]).max(), 150.0) and np.isclose(np.abs(tau[:, 3]).max(), 28.0)
    t = np.arange(1, len(q) + 1) * dynamic.robot.plant_time_step_s
    lag = np.abs(q0 + 3.0 * t[:, None] - q).max()
    assert lag > 0.02


def test_joint_path_check_under_an_uncertain_d_star(paper):
    # d* estimated twice too large (1.0 m for 0.49 m): placed with the estimate, the planned
    # path leaves the arm's reach; at the true scale, which the tracking follows, it does not.
    far = with_overrides(paper, d_star_estimate_m=1.0)
    alone = run_drake(with_overrides(far, **{"robot.d_star_uncertainty": [1.0, 1.0]}),
                      mode="ideal")
    assert alone.status == "unreachable" and "at the d* estimate" in alone.message
    assert len(alone.log["t_s"]) == 0  # refused before moving
    run = run_drake(far, mode="ideal")  # the default range, x0.5 to x2
    assert run.status == "converged", run.message
    # a path the arm follows only at other scales: a real warning, not a d*-range finding
    weak = [w for w in run.task.plan.warnings if "cannot follow the plan at the d* estimate" in w]
    assert weak and not any(is_d_star_finding(w) for w in weak), run.task.plan.warnings
    assert np.linalg.norm(run.log["p_TC"][-1] - paper.X_TD()[:3, 3]) < 3e-3
