"""One definition of each status for both loops, each provoked for real:
the ideal loop (``run_ideal``, no Drake) and the Drake diagram (``run_drake``, ideal camera;
rendered where it is cheap). Every test checks the outcome against ground truth computed
here from the scenario's geometry, not by the code under test."""

import numpy as np

from ivs_drake.core.raycast import Plate, hidden_marks
from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.drake.run import run_drake
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.supervisor import RUN_STATUSES

#: A reachable initial pose (found by a grid search over lines from mark 7 through P1's
#: plate) from which P1 hides mark 7 and every other mark is well inside the image.
HIDDEN_7_POSE = {"poses.X_TC_initial.translation_m": [-0.70564, -0.06436, -0.6],
                 "poses.X_TC_initial.thetau_rad": [-0.06856, 0.83828, 0.03056]}


def _both(scenario, controller=None):
    """The run of each loop: (ideal loop, Drake with its ideal camera)."""
    return run_ideal(scenario, controller), run_drake(scenario, mode="ideal",
                                                      controller=controller)


def _depths(scenario, R_TC, p_TC):
    """Z of every mark in the camera at the pose (R_TC, p_TC), from the scenario's marks."""
    return ((scenario.p_TM() - p_TC) @ R_TC)[:, 2]


def test_every_status_used_here_is_documented():
    assert {"fov_exit", "occluded", "feature_lost", "local_minimum", "joint_limit",
            "diverged", "timeout", "reconstruction_failed"} <= set(RUN_STATUSES)


def test_a_mark_hidden_in_the_first_image_is_occluded_in_both_loops(paper):
    scenario = with_overrides(paper, **HIDDEN_7_POSE)
    X = scenario.X_TC_initial()
    plates = [Plate(name, v, n) for name, (v, n) in zip(scenario.part_names(),
                                                        scenario.plates())]
    truth, by = hidden_marks(X[:3, 3], scenario.p_TM(), scenario.mark_part_index(), plates)
    assert np.flatnonzero(truth).tolist() == [6] and by[6] == 0  # mark 7, by P1
    runs = (*_both(scenario), run_drake(scenario, mode="rendered"))
    for run in runs:
        assert run.status == "occluded", run.message
        assert "marks [7] hidden (7: by P1)" in run.message
    assert "initial image" in runs[0].message
    for drake in runs[1:]:  # Drake: the loop's first frame, the arm never moved
        assert drake.message.startswith("t = 0.00 s (frame 0)")
        assert len(drake.log["t_s"]) == 1 and not np.any(drake.log["qdot"])


def test_a_mark_behind_the_camera_is_fov_exit_in_both_loops(paper):
    # Mid-run, ideal loop: classic IBVS with a high gain from the 170 degree rotation puts
    # every mark behind the camera within one frame (formerly "diverged" in this loop).
    fast = with_overrides(load_scenario("rotation170"), **{"control.lambda_per_s": 10.0})
    run = run_ideal(fast, "ibvs-mean")
    behind = _depths(fast, run.log["R_TC"][-1], run.log["p_TC"][-1]) <= 0
    assert behind.any()
    assert run.status == "fov_exit" and "behind the camera" in run.message, run.message
    # In both loops: a true camera mounted 0.55 m ahead of the nominal frame is past P1 at
    # the desired pose, so the marks of P1 are behind it in the image to teach.
    ahead = with_overrides(paper, **{"truth.mount_offset_m": [0.0, 0.0, 0.55]})
    X = ahead.X_TD() @ ahead.X_CC_true()
    behind = _depths(ahead, X[:3, :3], X[:3, 3]) <= 0
    assert np.flatnonzero(behind).tolist() == [0, 1, 2, 3]
    for run in (*_both(ahead, "ibvs-desired"), run_drake(ahead, mode="rendered",
                                                        controller="ibvs-desired")):
        assert run.status == "fov_exit", run.message
        assert run.message.startswith("the desired image: ")
        assert all(f"{j}: behind the camera" in run.message for j in (1, 2, 3, 4))


def test_feature_lost_in_both_loops(paper):
    # The extractor keeps blobs of >= 40 px: mark 5's disk (42 px in the first image)
    # shrinks below that as classic IBVS turns the camera, while every mark stays inside
    # the image and unhidden: neither fov_exit nor occluded.
    small = with_overrides(paper, **{"vision.min_area_px": 40.0})
    for run in _both(small, "ibvs-current"):
        assert run.status == "feature_lost", run.message
        assert "5: its disk" in run.message
        X_TC_R, p_TC = run.log["R_TC"][-1], run.log["p_TC"][-1]
        p_CM = (small.p_TM() - p_TC) @ X_TC_R
        radius = small.camera.fx_px * small.target.mark_radius_m / p_CM[:, 2]
        normal = small.target.parts[1].normal()  # P2 carries mark 5
        ray = p_TC - small.p_TM()[4]
        area = np.pi * radius[4] ** 2 * (ray @ normal) / np.linalg.norm(ray)
        assert area < 40.0  # ground truth: the disk's image is smaller than a blob kept
        uv = p_CM[:, :2] / p_CM[:, 2:] * small.camera.fx_px + [small.camera.cx_px,
                                                                 small.camera.cy_px]
        assert np.all((uv > 10) & (uv < [630, 470]))  # every centre well inside the image
        assert not run.log["hidden"][-1].any()


def test_run_timeout_in_both_loops(paper):
    short = with_overrides(paper, **{"control.timeout_s": 0.3, "control.converged_hold_s": 0.1})
    for run in _both(short, "ibvs-current"):
        assert run.status == "timeout", run.message
        assert run.log["t_s"][-1] > 0.3
        error = np.linalg.norm(run.log["s"][-1] - run.s_goal, axis=1)
        assert np.sqrt(np.mean(error**2)) > short.control.converged_error_px


def test_run_diverged_in_both_loops():
    # Classic IBVS with L at the current features retreats from a 170 degree rotation.
    scenario = with_overrides(load_scenario("rotation170"),
                              **{"control.divergence_factor": 1.1})
    d0 = np.linalg.norm(scenario.X_TC_initial()[:3, 3])
    for run in _both(scenario, "ibvs-current"):
        assert run.status == "diverged", run.message
        assert "ran away" in run.message
        assert np.linalg.norm(run.log["p_TC"][-1]) > 1.1 * d0


def test_planner_diverged_in_both_loops():
    # Stage one alone on large_motion with a visibility gain 100 times the paper's: its
    # repulsion pushes |Y| to about twice |Y_i|.
    scenario = with_overrides(load_scenario("large_motion"), **{
        "planner.method": "potential-field", "planner.gamma": 1e6,
        "planner.divergence_factor": 1.5})
    X_DC = scenario.X_DC_initial()
    Y_i = np.concatenate([X_DC[:3, 3] / scenario.d_star_m(), thetau_from_rotation(X_DC[:3, :3])])
    for run in _both(scenario):
        assert run.status == "diverged" and "grew beyond 1.5 |Y_i|" in run.message, \
            run.message
        assert np.linalg.norm(run.task.plan.Y[-1]) > 1.5 * np.linalg.norm(Y_i) * (1 - 1e-6)
        assert len(run.log["t_s"]) == 0  # nothing moved


def test_planner_local_minimum_when_every_step_crosses_a_barrier(paper):
    # Ten times the step and no halving: a step soon jumps over a barrier.
    scenario = with_overrides(paper, **{"planner.method": "potential-field",
                                        "planner.eps": 0.1, "planner.max_halvings": 0})
    for run in _both(scenario):
        assert run.status == "local_minimum", run.message
        assert "every step crosses a barrier" in run.message
        assert np.linalg.norm(run.task.plan.Y[-1]) > scenario.planner.eps  # not at the goal
        assert len(run.log["t_s"]) == 0


def _turned(paper, translation_m=0.0, **overrides):
    """paper with the initial camera turned 0.2 rad about the desired one's optical axis and
    moved by translation_m (along a fixed direction) from the desired position."""
    X_TD = paper.X_TD()
    R = X_TD[:3, :3] @ rotation_from_thetau([0.0, 0.0, 0.2])
    p = X_TD[:3, 3] + translation_m * np.array([1.0, 0.5, 0.2]) / np.linalg.norm([1, 0.5, 0.2])
    return with_overrides(paper, **{"poses.X_TC_initial.translation_m": p.tolist(),
                                    "poses.X_TC_initial.thetau_rad":
                                        thetau_from_rotation(R).tolist()}, **overrides)


def test_a_pure_rotation_is_reconstruction_failed(paper):
    """The images hold no depth information. The ideal loop starts exactly there: reconstruct
    says so. Drake starts where the arm's inverse kinematics puts the camera (within 1e-6 m):
    reconstruct returns depths from that micrometre of parallax, and the check of
    core.reconstruction, which plan_task calls, refuses them (badly conditioned): no plan,
    no motion."""
    spun = _turned(paper)
    assert np.array_equal(spun.X_TC_initial()[:3, 3], paper.X_TD()[:3, 3])  # truth: t = 0
    run = run_ideal(spun)
    assert run.status == "reconstruction_failed" and "pure rotation" in run.message, run.message
    assert len(run.log["t_s"]) == 0
    drake = run_drake(spun, mode="ideal")
    assert drake.status == "reconstruction_failed", drake.message
    assert "badly conditioned" in drake.message
    assert drake.task.recon is None and len(drake.log["t_s"]) == 0


def test_a_near_pure_rotation_with_noise_is_reconstruction_failed_in_both_loops(paper):
    # 5 mm of translation (|t| = 0.01 d*) and 0.5 px of noise: rho* comes out tens of per
    # cent off (docs/method.md sec. 9.11); both loops refuse the reconstruction.
    scenario = _turned(paper, 0.005, noise_px=0.5, noise_seed=0,
                       **{"control.converged_error_px": 1.5})
    for run in _both(scenario):
        assert run.status == "reconstruction_failed", run.message
        assert "badly conditioned" in run.message or "reprojection error" in run.message
        assert len(run.log["t_s"]) == 0


def test_joint_limit_while_servoing_is_a_status(paper):
    """Drake only (the ideal loop has no arm). Classic IBVS from the paper's pose brings the
    elbow from 2.23 rad to 1.70 rad of its limit; with a 2 rad margin the controller has to
    stop it on the way: the run ends joint_limit instead of moving the camera otherwise
    than commanded. With the scenario's margin (0.1 rad) the same run converges."""
    run = run_drake(paper, mode="ideal", controller="ibvs-current")
    assert run.status == "converged", run.message
    tight = with_overrides(paper, **{"robot.joint_limit_margin_rad": 2.0})
    run = run_drake(tight, mode="ideal", controller="ibvs-current")
    assert run.status == "joint_limit", run.message
    assert "joint 3 (elbow_joint)" in run.message
    low, high = run.joint_limits_rad
    q = run.log["q"]
    room = np.minimum(q - low, high - q)
    assert room[0, 2] > 2.0 and room[-1, 2] <= 2.0 + 1e-9  # ground truth: it reached the margin
    assert np.all(room[:-1].min(axis=1) > 2.0 - 1e-9)  # and not before the last frame
