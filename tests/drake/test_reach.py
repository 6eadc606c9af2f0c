"""The arm's elbow reach (ivs_drake.drake.reach), judged by the plant's own joints: the bend
computed from a camera pose is the elbow joint's angle; the global stage's reach test refuses
configurations whose camera pose, at the d* estimate, needs the elbow straighter."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.math import RigidTransform

from ivs_drake.core.pose import invert_pose, make_pose
from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.joint_path_check import planned_world_poses
from ivs_drake.drake.reach import ElbowReach, reach_test
from ivs_drake.scenario import load_scenario

ELBOW = 2  # the elbow joint's index (UR5E_JOINTS order)
D_STAR_M = 0.5
Y_START = np.array([0.3, -0.2, 0.1, 0.2, -0.1, 0.4])


@pytest.fixture(scope="module")
def arm():
    robot = load_scenario("paper").robot
    return ArmKinematics(RigidTransform(robot.X_WBase.X())), np.array(robot.q_seed_rad)


def _robot(min_elbow_bend_rad):
    """The paper's robot section with that min_elbow_bend_rad (checked by RobotConfig)."""
    return replace(load_scenario("paper").robot, min_elbow_bend_rad=min_elbow_bend_rad)


def _with_elbow(q, bend):
    q = np.array(q, dtype=float)
    q[ELBOW] = bend
    return q


def _Y_of(X_WC, X_WC_initial):
    """The configuration Y = [p_DC / d*; theta*u of R_DC] whose camera pose, placed as the
    reach test places it (X_WD = X_WC_initial X_DC(Y_START)^-1), is X_WC (written out)."""
    X_DC_start = make_pose(rotation_from_thetau(Y_START[3:]), D_STAR_M * Y_START[:3])
    X_DC = invert_pose(X_WC_initial @ invert_pose(X_DC_start)) @ X_WC
    return np.concatenate([X_DC[:3, 3] / D_STAR_M, thetau_from_rotation(X_DC[:3, :3])])


def test_the_bend_from_a_camera_pose_is_the_elbow_joint(arm):
    kin, q_seed = arm
    reach = ElbowReach(kin, q_seed)
    rng = np.random.default_rng(3)
    qs = q_seed + rng.uniform(-0.4, 0.4, size=(12, 6))  # the seed's branches
    bends = reach.bend_rad(np.array([kin.camera_pose(q) for q in qs]))
    np.testing.assert_allclose(bends, np.abs(qs[:, ELBOW]), atol=1e-7)
    far = kin.camera_pose(q_seed)
    far[:3, 3] += 2.0 * (far[:3, 3] - kin.body_origins(q_seed, ["upper_arm_link"])[0])
    assert np.isnan(reach.bend_rad(far[None]))[0]  # out of reach: no bend


def test_the_reach_test_refuses_a_straighter_elbow_than_asked(arm):
    kin, q_seed = arm
    X_WC_initial = kin.camera_pose(q_seed)
    reachable = reach_test(kin, _robot(0.2), D_STAR_M, X_WC_initial, q_seed)
    bends = (0.05, 0.15, 0.25, 0.6)
    Y = np.array([_Y_of(kin.camera_pose(_with_elbow(q_seed, b)), X_WC_initial) for b in bends])
    np.testing.assert_array_equal(reachable(Y, Y_START), [False, False, True, True])
    assert reachable(Y_START[None], Y_START)[0]  # the start itself (bend 0.92 rad)
    with pytest.raises(ValueError, match="min_elbow_bend_rad"):
        reach_test(kin, SimpleNamespace(min_elbow_bend_rad=-0.1), D_STAR_M, X_WC_initial, q_seed)


def test_a_start_with_a_straighter_elbow_relaxes_the_bound_to_its_own(arm):
    kin, q_seed = arm
    q_start = _with_elbow(q_seed, 0.12)
    X_WC_initial = kin.camera_pose(q_start)
    reachable = reach_test(kin, _robot(0.2), D_STAR_M, X_WC_initial, q_start)
    Y = np.array([_Y_of(kin.camera_pose(_with_elbow(q_seed, b)), X_WC_initial)
                  for b in (0.08, 0.14)])
    np.testing.assert_array_equal(reachable(Y, Y_START), [False, True])


def test_an_estimate_that_puts_the_goal_out_of_reach_leaves_every_configuration(arm):
    """With the d* estimate far off (the taught goal, which the arm reached, placed out of
    reach), the test cannot tell and refuses nothing, not even a straight elbow."""
    kin, q_seed = arm
    X_WC_initial = kin.camera_pose(q_seed)
    straight = _Y_of(kin.camera_pose(_with_elbow(q_seed, 0.02)), X_WC_initial)
    far_start = np.array([0.0, 0.0, 4.0, 0.0, 0.0, 0.0])  # the goal 4 d* = 2 m ahead
    reachable = reach_test(kin, _robot(0.2), D_STAR_M, X_WC_initial, q_seed)
    goal = reachable(np.zeros((1, 6)), Y_START)  # the goal at Y_START's placement: reached
    assert goal[0] and not reachable(straight[None], Y_START)[0]
    assert reachable(np.array([straight, np.zeros(6)]), far_start).all()


def test_an_estimate_that_puts_the_goal_out_of_reach_judges_at_a_scale_that_does_not(arm):
    """d* estimated x2 the truth: placed at the estimate the taught goal (elbow bent 0.6
    rad, reached by the arm) is out of reach, so the test places the path at the range's
    nearest scale that reaches it, x0.5 here (the truth): a configuration needing the elbow
    straighter than asked is refused there, one bent enough is kept (ground truth: the
    bends are the joints the poses were made from)."""
    kin, q_seed = arm
    X_WC_initial, X_WD = kin.camera_pose(q_seed), kin.camera_pose(_with_elbow(q_seed, 0.6))

    def Y_of(X_WC):  # Y at the TRUE distance D_STAR_M, the goal frame D at X_WD
        X_DC = invert_pose(X_WD) @ X_WC
        return np.concatenate([X_DC[:3, 3] / D_STAR_M, thetau_from_rotation(X_DC[:3, :3])])

    Y_start = Y_of(X_WC_initial)
    reach = ElbowReach(kin, q_seed)
    goal_at_estimate = planned_world_poses(np.array([Y_start, np.zeros(6)]), X_WC_initial,
                                           2 * D_STAR_M)[1]
    assert np.isnan(reach.bend_rad(goal_at_estimate[None]))[0]  # the premise
    reachable = reach_test(kin, _robot(0.2), 2 * D_STAR_M, X_WC_initial, q_seed)
    Y = np.array([Y_of(kin.camera_pose(_with_elbow(q_seed, b))) for b in (0.1, 0.3)])
    np.testing.assert_array_equal(reachable(Y, Y_start), [False, True])
    assert reachable(np.zeros((1, 6)), Y_start)[0]  # the goal itself
