"""Each servoing LeafSystem alone, with fixed inputs (CreateDefaultContext, FixValue, Eval)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from ivs_drake.core.interaction import interaction_matrix_pixels
from ivs_drake.core.pixel_noise import frame_noise
from ivs_drake.core.pose import invert_pose, transform_points
from ivs_drake.drake.arm import add_arm, camera_frame
from ivs_drake.drake.kinematics import camera_jacobian, solve_ik
from ivs_drake.drake.systems.ibvs_controller import IbvsController, JointCommandParams
from ivs_drake.drake.systems.ideal_camera import IdealCamera
from ivs_drake.drake.systems.image_trajectory_source import ImageTrajectorySource
from ivs_drake.drake.task_setup import exact_camera
from ivs_drake.servo.planning import plan_task
from ivs_drake.servo.task import servo_law


@pytest.fixture(scope="module")
def arm(paper):
    plant = MultibodyPlant(time_step=0.0)
    model = add_arm(plant, RigidTransform(paper.robot.X_WBase.X()))
    plant.Finalize()
    frame_C = camera_frame(plant, model)
    context = plant.CreateDefaultContext()
    X_WT = paper.robot.X_WT.X()
    q_i, ok, _ = solve_ik(plant, context, frame_C, X_WT @ paper.X_TC_initial(),
                          paper.robot.q_seed_rad, tol_m=1e-9, tol_rad=1e-9, max_iters=100)
    assert ok
    return plant, frame_C, q_i


def test_image_trajectory_source_outputs_the_timed_plan(paper):
    task = plan_task(paper, paper.desired_image(), paper.initial_image())
    assert task.plan.status == "converged"
    source = ImageTrajectorySource(paper.desired_image(), task.trajectory)
    context = source.CreateDefaultContext()
    s0 = source.GetOutputPort("s_star").Eval(context).reshape(-1, 2)
    np.testing.assert_allclose(s0, paper.initial_image(), atol=1e-6)  # s*(0) = s_i
    t = 0.5 * task.trajectory.duration_s
    context.SetTime(t)
    np.testing.assert_allclose(source.GetOutputPort("s_star_dot").Eval(context),
                               task.trajectory.s_star_dot(t).ravel(), atol=1e-12)
    np.testing.assert_allclose(source.GetOutputPort("rho_star").Eval(context),
                               task.trajectory.rho_star(t), atol=1e-12)
    context.SetTime(task.trajectory.duration_s + 1.0)
    np.testing.assert_allclose(source.GetOutputPort("s_star").Eval(context).reshape(-1, 2),
                               task.plan.s[-1], atol=1e-9)  # then the desired image, held
    np.testing.assert_array_equal(source.GetOutputPort("s_star_dot").Eval(context), 0.0)


def test_image_trajectory_source_without_a_plan_holds_the_goal(paper):
    source = ImageTrajectorySource(paper.desired_image())
    context = source.CreateDefaultContext()
    context.SetTime(3.0)
    np.testing.assert_array_equal(source.GetOutputPort("s_star").Eval(context),
                                  paper.desired_image().ravel())
    np.testing.assert_array_equal(source.GetOutputPort("s_star_dot").Eval(context), 0.0)
    np.testing.assert_array_equal(source.GetOutputPort("rho_star").Eval(context), 1.0)
    with pytest.raises(ValueError, match="s_goal must be"):
        ImageTrajectorySource(np.full((3, 2), np.nan))
    task = plan_task(paper, paper.desired_image(), paper.initial_image())
    with pytest.raises(ValueError, match="the trajectory has 11 marks, s_goal 3"):
        ImageTrajectorySource(np.zeros((3, 2)), task.trajectory)


def test_ideal_camera_projects_the_true_marks(paper, arm):
    plant, frame_C, q_i = arm
    X_WT = paper.robot.X_WT.X()
    camera = IdealCamera(exact_camera(paper), plant, frame_C, X_WT,
                         period_s=paper.camera.period_s)
    context = camera.CreateDefaultContext()
    camera.GetInputPort("q").FixValue(context, q_i)
    uv = camera.GetOutputPort("features").Eval(context).reshape(-1, 2)
    np.testing.assert_allclose(uv, paper.initial_image(), atol=1e-6)  # IK to 1e-9
    assert camera.GetOutputPort("found").Eval(context).all()
    assert not camera.GetOutputPort("view").Eval(context).hidden.any()
    X_WC = camera.GetOutputPort("X_WC").Eval(context)  # a RigidTransform, not 16 numbers
    np.testing.assert_allclose(X_WC.GetAsMatrix4(), X_WT @ paper.X_TC_initial(), atol=1e-8)
    # With noise: the features of frame k are the exact view plus frame_noise(seed, k).
    noisy = IdealCamera(exact_camera(paper), plant, frame_C, X_WT, period_s=0.04,
                        noise_px=0.5, noise_seed=3)
    context = noisy.CreateDefaultContext()
    noisy.GetInputPort("q").FixValue(context, q_i)
    context.SetTime(7 * 0.04)
    residual = noisy.GetOutputPort("features").Eval(context).reshape(-1, 2) - uv
    np.testing.assert_allclose(residual, frame_noise(3, 7, len(uv), 0.5), atol=1e-9)


def test_controller_realizes_the_tracking_law_in_joint_space(paper, arm):
    plant, frame_C, q_i = arm
    s_star = paper.desired_image()
    X_TC = paper.X_TC_initial()
    depth = transform_points(invert_pose(X_TC), paper.p_TM())[:, 2]
    controller = IbvsController(servo_law(paper, "planned", s_star, depth), plant, frame_C,
                                _joint_params(paper))
    context = controller.CreateDefaultContext()
    s = paper.initial_image()
    # s = s*(t): the command is the feed-forward term alone; make ds*/dt a real motion.
    T_true = np.array([0.01, -0.02, 0.005, 0.02, 0.01, -0.03])
    s_dot = (interaction_matrix_pixels(s, depth, paper.camera.intrinsics().K) @ T_true)
    rho = depth / paper.d_star_estimate_m
    for name, value in (("features", s.ravel()), ("found", np.ones(11)), ("s_star", s.ravel()),
                        ("s_star_dot", s_dot), ("rho_star", rho), ("depth", depth), ("q", q_i)):
        controller.GetInputPort(name).FixValue(context, value)
    T_c = controller.GetOutputPort("T_c").Eval(context)
    np.testing.assert_allclose(T_c, T_true, atol=1e-9)
    qdot = controller.GetOutputPort("qdot").Eval(context)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q_i)
    np.testing.assert_allclose(camera_jacobian(plant, plant_context, frame_C) @ qdot, T_true,
                               atol=1e-6)
    # A missing mark: safe stop.
    found = np.ones(11)
    found[6] = 0.0
    controller.GetInputPort("found").FixValue(context, found)
    np.testing.assert_array_equal(controller.GetOutputPort("qdot").Eval(context), 0.0)


def _joint_params(scenario):
    r = scenario.robot
    return JointCommandParams(r.damping, r.sigma_threshold, r.joint_limit_margin_rad,
                              scenario.camera.period_s)


def test_controller_refuses_unknown_law(paper):
    with pytest.raises(ValueError, match="law must be one of"):
        servo_law(paper, "magic", paper.desired_image(), np.ones(11))
