"""The task poses' inverse kinematics without a seed tied to one pose, the reasons a pose is
out of reach, and the automatic base placement."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from pydrake.math import RigidTransform

from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.base_placement import place_scenario_base, with_placed_base
from ivs_drake.drake.joint_path_check import ik_options
from ivs_drake.drake.pose_ik import (
    pose_candidates,
    solve_pose,
    solve_task_poses,
    unreachable_reason,
)
from ivs_drake.scenario import load_scenario

# The UR5e's published DH lengths (m, models/ur5e.urdf) and the camera 0.05 m past tool0.
D1, A2, A3, D4, D5, D6, CAMERA_M = 0.1625, 0.425, 0.3922, 0.1333, 0.0997, 0.0996, 0.05


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


@pytest.fixture(scope="module")
def paper_arm(paper):
    return ArmKinematics(RigidTransform(paper.robot.X_WBase.X()))


def test_a_pose_the_papers_seed_misses_is_solved_on_another_branch(paper, paper_arm):
    robot = paper.robot
    X_WC = paper_arm.camera_pose([1.9, -1.3, -1.2, -0.5, 1.9, 0.8])  # elbow the other way
    assert not paper_arm.ik(X_WC, robot.q_seed_rad, **ik_options(robot))[1]
    lo, hi = paper_arm.limits
    for seed in (None, robot.q_seed_rad):  # no seed; the seed failing
        pose = solve_pose(paper_arm, replace(robot, q_seed_rad=seed), X_WC)
        assert pose.ok and pose.seed.startswith("branch seed")
        assert np.all(pose.q >= lo + robot.joint_limit_margin_rad)
        assert np.all(pose.q <= hi - robot.joint_limit_margin_rad)
        X = paper_arm.camera_pose(pose.q)
        np.testing.assert_allclose(X[:3, 3], X_WC[:3, 3], atol=1e-6)
        np.testing.assert_allclose(X[:3, :3], X_WC[:3, :3], atol=1e-6)


def test_a_pose_2_m_away_is_short_by_the_link_lengths():
    """The camera 2 m along the base's +x at the shoulder's height, looking along +x: the
    wrist-3 centre is (2 - d6 - 0.05) m from the pan axis, the wrist-2 axis vertical, so
    wrist 1 is sqrt(h^2 - d4^2 + d5^2) from the shoulder on every branch."""
    kin = ArmKinematics()
    X_WC = np.eye(4)
    X_WC[:3, :3] = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=float)  # z_C = +x
    X_WC[:3, 3] = [2.0, 0.0, D1]
    robot = replace(load_scenario("paper").robot, q_seed_rad=None)
    initial, desired = solve_task_poses(kin, robot, X_WC, X_WC)
    h = 2.0 - D6 - CAMERA_M
    short_mm = 1e3 * (math.sqrt(h**2 - D4**2 + D5**2) - (A2 + A3))
    assert not initial.ok and not desired.ok
    assert f"it lies {short_mm:.1f} mm beyond the arm's reach" in initial.reason
    assert f"a2 + a3 = {1e3 * (A2 + A3):.1f} mm" in initial.reason


def test_a_pose_needing_the_pan_beyond_its_limit_names_the_joint():
    kin = ArmKinematics()
    robot = load_scenario("paper").robot
    X_WC = kin.camera_pose([2.0, -1.3, 1.2, -1.5, -1.5, 0.3])
    lo, hi = kin.limits
    lo[0], hi[0] = -0.5, 0.5  # the pan may not turn toward the pose on either shoulder
    found, free, best = pose_candidates(kin, X_WC, robot, lo, hi)
    assert not found and free
    reason = unreachable_reason(kin, X_WC, robot, free, best, lo, hi)
    # The pan angles that put the wrist-3 centre p5 in the arm's plane (standard UR IK).
    p5 = X_WC[:3, 3] - (D6 + CAMERA_M) * X_WC[:3, 2]
    r, phi = math.hypot(p5[0], p5[1]), math.atan2(p5[1], p5[0])
    pans = [math.remainder(phi + math.pi / 2 + s * math.acos(D4 / r), 2 * math.pi)
            for s in (1, -1)]
    assert all(abs(pan) > 0.5 for pan in pans)
    pan = min(pans, key=lambda a: abs(a) - 0.5)  # the one least beyond its limit
    limit = math.copysign(0.5, pan)
    assert (f"shoulder_pan_joint at {pan:.4g} rad, {abs(pan) - 0.5:.3g} rad beyond its "
            f"limit {limit:.4g} rad") in reason


#: q_initial, q_desired of the built-in scenarios from their q_seed_rad, computed with the
#: code before the seedless inverse kinematics existed (single seeded solves).
BUILT_IN_JOINTS = {
    "paper": (
        [1.6841176203809352, -0.8825873211574967, 0.9151820707116022, -0.9514325947478106,
         -1.0822437012085204, -2.064364944720248],
        [2.726396800190782, -1.3711193448278163, 1.4462930012849498, -1.6459699824754144,
         -1.5707963235522218, -1.9859921806621341]),
    "rotation170": (
        [2.685705103213153, -1.4326366514120932, 1.4860784591702743, -1.624238137411247,
         -1.5707969505770756, 1.28944169551955],
        [2.7263968088201436, -1.3711193425724513, 1.4462930185186378, -1.6459700029827558,
         -1.5707963267626448, 4.297193135615041]),
    "large_motion": (
        [2.109295953293095, -1.7221336402343455, 1.8049671931506648, -1.0610658333552923,
         -1.293094587207277, 1.4621921971812422],
        [3.5108544023502195, -1.5892204362882634, 1.9483098797140124, -1.9298857701270578,
         -1.5707963269113465, 5.0816507294635125]),
}


@pytest.mark.parametrize("name", sorted(BUILT_IN_JOINTS))
def test_built_in_scenarios_keep_their_joint_solutions(name):
    scenario = load_scenario(name)
    robot = scenario.robot
    kin = ArmKinematics(RigidTransform(robot.X_WBase.X()))
    X_WT = robot.X_WT.X()
    initial, desired = solve_task_poses(kin, robot, X_WT @ scenario.X_TC_initial(),
                                        X_WT @ scenario.X_TD())
    assert initial.q.tolist() == BUILT_IN_JOINTS[name][0]
    assert desired.q.tolist() == BUILT_IN_JOINTS[name][1]


def test_a_scenario_without_a_base_gets_one_from_which_both_poses_are_reachable(paper):
    robot = replace(paper.robot, X_WBase=None, q_seed_rad=None, base_search_radii_m=(0.55,),
                    base_search_azimuth_step_deg=90.0)
    scenario = replace(paper, robot=robot)
    placement = place_scenario_base(scenario)
    assert placement.placed and placement.status == "ok" and placement.cells == 4
    assert place_scenario_base(scenario) is placement  # once per scenario
    placed = with_placed_base(scenario)
    X_WBase = placed.robot.X_WBase.X()
    np.testing.assert_allclose(X_WBase, placement.X_WBase, atol=1e-12)
    assert math.isclose(np.hypot(*X_WBase[:2, 3]), 0.55) and X_WBase[2, 3] == 0.3
    np.testing.assert_allclose(X_WBase[:3, 2], [0, 0, 1], atol=1e-12)  # upright
    kin = ArmKinematics(RigidTransform(X_WBase))
    X_WT = robot.X_WT.X()
    targets = (X_WT @ scenario.X_TC_initial(), X_WT @ scenario.X_TD())
    for pose, X_WC in zip(solve_task_poses(kin, placed.robot, *targets), targets):
        assert pose.ok
        np.testing.assert_allclose(kin.camera_pose(pose.q), X_WC, atol=1e-6)
