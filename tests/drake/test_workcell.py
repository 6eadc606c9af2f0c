"""The workcell in Drake runs and in the plan, against geometry the code under test did not
make: hand-placed obstacles on the lines of sight and on the camera's straight path, the
true camera's poses, and core ray casting of the logged poses."""

import itertools

import numpy as np
import pytest

from ivs_drake.core.obstacles import Primitive, first_hit
from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.plan_tests import reconstructed_marks_D
from ivs_drake.drake.pose_ik import solve_task_poses
from ivs_drake.drake.run import run_drake
from ivs_drake.drake.workcell_check import WorkcellCheck
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.planning import reconstruct_task
from ivs_drake.servo.true_camera import TrueCamera


def _obstacle(name, shape, p_W, **size):
    return {"name": name, "shape": shape, **size,
            "X_WO": {"translation_m": [float(x) for x in p_W], "thetau_rad": [0, 0, 0]}}


def _world(scenario):
    """(p_WC initial (3,), p_WD (3,), p_WM (n, 3)) of the scenario's true geometry."""
    X_WT = scenario.X_WT()
    return ((X_WT @ scenario.X_TC_initial())[:3, 3], (X_WT @ scenario.X_TD())[:3, 3],
            scenario.p_TM() @ X_WT[:3, :3].T + X_WT[:3, 3])


@pytest.fixture(scope="module")
def ball_on_a_line_of_sight():
    """The paper task with a 3 cm ball halfway between the straight camera path's midpoint
    and mark index 0: the first and desired images show every mark."""
    paper = load_scenario("paper")
    p_WC, p_WD, p_WM = _world(paper)
    mid = 0.5 * (p_WC + p_WD)
    centre = mid + 0.5 * (p_WM[0] - mid)
    return with_overrides(paper, **{"workcell.obstacles": [
        _obstacle("ball", "sphere", centre, radius_m=0.03)]})


def test_an_obstacle_on_the_way_hides_a_mark_from_a_classic_law_and_is_named(
        ball_on_a_line_of_sight):
    """IBVS to s* alone walks the camera into the ball's shadow: the run ends occluded, the
    message naming the ball; at the last logged pose, core ray casting of the segment from
    the camera to the hidden mark meets the ball."""
    s = ball_on_a_line_of_sight
    run = run_drake(s, mode="ideal", controller="ibvs-current")
    assert run.status == "occluded" and "by obstacle ball" in run.message
    hidden = np.flatnonzero(np.asarray(run.log["hidden"])[-1])
    assert len(hidden)
    X_WT = s.X_WT()
    p_WC = X_WT[:3, :3] @ np.asarray(run.log["p_TC"])[-1] + X_WT[:3, 3]
    _, _, p_WM = _world(s)
    ball = s.workcell.primitives()[0]
    assert (first_hit([ball], p_WC, p_WM[hidden]) == 0).all()


def test_the_planned_law_goes_round_an_obstacle_stage_one_does_not_know(
        ball_on_a_line_of_sight):
    """Stage one (the paper's potentials) does not know the ball: its path is refused as
    occluded and the global stage's path converges with every mark seen in every frame and
    the arm never within the run's clearance of anything (Drake's distance queries)."""
    s = ball_on_a_line_of_sight
    run = run_drake(s, mode="ideal", controller="planned")
    plan = run.task.plan
    assert plan.stage == "global" and plan.stage_one["status"] == "occluded"
    assert "obstacle ball" in plan.stage_one["message"]
    assert run.status == "converged"
    assert not np.asarray(run.log["hidden"]).any()
    assert np.min(run.log["clearance_m"]) > s.robot.collision_clearance_m


def test_a_classic_law_driven_into_a_box_ends_in_collision():
    """PBVS moves the camera centre along the straight line to the desired pose: a 4 cm box
    on that line, off every line of sight of the first and desired images, is hit. The run
    ends with the status collision naming the box, at a frame where the camera centre is
    within 0.15 m of the box (its own geometry: no collision shape is that large)."""
    paper = load_scenario("paper")
    p_WC, p_WD, _ = _world(paper)
    centre = p_WC + 0.35 * (p_WD - p_WC)
    s = with_overrides(paper, **{"workcell.obstacles": [
        _obstacle("crate", "box", centre, size_m=[0.04, 0.04, 0.04])]})
    truth = TrueCamera(s)
    assert not truth.view(s.X_TC_initial()).hidden.any()
    assert not truth.view(s.X_TD()).hidden.any()
    run = run_drake(s, mode="ideal", controller="pbvs")
    assert run.status == "collision", run.message
    assert "crate" in run.message
    X_WT = s.X_WT()
    p_WC_end = X_WT[:3, :3] @ np.asarray(run.log["p_TC"])[-1] + X_WT[:3, 3]
    assert s.workcell.primitives()[0].contains(p_WC_end, 0.15)
    free = run_drake(paper, mode="ideal", controller="pbvs")
    assert free.status != "collision"
    # The image-error figure shades the frames within the planning clearance: the last one.
    from matplotlib.figure import Figure

    from ivs_drake.report.curve_panels import plot_image_error
    from ivs_drake.report.timeseries import run_series

    series = run_series(run, s, mode="ideal")
    ax = Figure().subplots()
    plot_image_error(series, ax)
    close = np.flatnonzero(series.columns["clearance_m"] < s.workcell.planning_clearance_m)
    spans = [patch.get_x() + patch.get_width() / 2 for patch in ax.patches]
    assert len(close) and len(spans) == len(close)
    assert np.allclose(spans, series.t_s[close])


def test_lines_of_sight_are_checked_at_the_d_star_the_arm_measures_not_the_estimate():
    """The estimate d* is 0.71 times the true one. A 1.6 cm ball on a line of sight of the
    straight path placed at the TRUE d* hides a mark there (the true camera says so); placed
    at the estimate, the same path is clear. The workcell check, told the displacement the
    arm measures, refuses the path (occluded); checked at the estimate alone, it would
    accept it."""
    paper = with_overrides(load_scenario("paper"), d_star_estimate_m=0.35)
    X_WT = paper.X_WT()
    X_WC_i, X_WC_d = X_WT @ paper.X_TC_initial(), X_WT @ paper.X_TD()
    kin = ArmKinematics(paper.robot.X_WBase.X())
    initial, desired = solve_task_poses(kin, paper.robot, X_WC_i, X_WC_d)
    recon, failure = reconstruct_task(paper, paper.desired_image(), paper.initial_image())
    assert failure is None
    Y_start = np.concatenate([recon.t, _thetau(recon.R_DC)])
    Y = np.linspace(Y_start, np.zeros(6), 41)
    d_true = paper.d_star_m()
    # The true camera path, placed at the true d*, and a ball on its middle line of sight.
    cell_free = WorkcellCheck(paper, kin, initial.q, X_WC_i,
                              reconstructed_marks_D(recon, paper.camera.intrinsics().K))
    X_WC_true, p_WM_true = cell_free._placed(Y, Y_start, d_true)
    X_WC_est, p_WM_est = cell_free._placed(Y, Y_start, paper.d_star_estimate_m)
    s = None
    for k, j, fraction in itertools.product(range(2, 40, 2), range(len(p_WM_true)),
                                            np.linspace(0.05, 0.95, 19)):
        centre = X_WC_true[k, :3, 3] + fraction * (p_WM_true[j] - X_WC_true[k, :3, 3])
        ball = Primitive.sphere("ball", _translation(centre), 0.008)
        clear_ends = (first_hit([ball], X_WC_true[[0, -1], None, :3, 3], p_WM_true[None]) < 0)
        if clear_ends.all() and (first_hit([ball], X_WC_est[:, None, :3, 3], p_WM_est[None],
                                           0.006) < 0).all():
            s = with_overrides(paper, **{"workcell.obstacles": [
                _obstacle("ball", "sphere", centre, radius_m=0.008)]})
            break
    assert s is not None  # a ball on a true line of sight, clear of every estimated one
    truth = TrueCamera(s)
    X_TW = np.linalg.inv(X_WT)
    hidden_true = [truth.view(X_TW @ X).hidden.any() for X in X_WC_true]
    assert hidden_true[k] and not hidden_true[0] and not hidden_true[-1]
    K = paper.camera.intrinsics().K
    p_DC = kin.displacement(desired.q, initial.q)[:3, 3]
    measured = WorkcellCheck(s, kin, initial.q, X_WC_i, reconstructed_marks_D(recon, K), p_DC)
    verdict = measured.path_verdict(Y, Y_start)
    assert verdict is not None and verdict[0] == "occluded" and "obstacle ball" in verdict[1]
    at_estimate = WorkcellCheck(with_overrides(s, **{"robot.d_star_uncertainty": [1, 1]}),
                                kin, initial.q, X_WC_i, reconstructed_marks_D(recon, K))
    assert at_estimate.path_verdict(Y, Y_start) is None


def _thetau(R):
    from ivs_drake.core.rotation import thetau_from_rotation
    return thetau_from_rotation(R)


def _translation(p):
    X = np.eye(4)
    X[:3, 3] = p
    return X


def _slot(X_WC_mid, gap_m):
    """Two 1 cm walls, one each side of the camera body (a 6 x 4 x 4 cm box centred 2.5 cm
    behind the optical centre, models/ur5e.urdf) along the camera's x, gap_m from it, as
    deep as the body and 2 cm long along the camera's y: a slot the camera moves through."""
    walls = []
    for name, side in (("left", -1.0), ("right", 1.0)):
        X = X_WC_mid.copy()
        X[:3, 3] = X_WC_mid[:3, :3] @ np.array([side * (0.03 + gap_m + 0.005), 0.0, -0.025]) \
            + X_WC_mid[:3, 3]
        walls.append({"name": name, "shape": "box", "size_m": [0.01, 0.02, 0.04],
                      "X_WO": {"translation_m": X[:3, 3].tolist(),
                               "thetau_rad": _thetau(X[:3, :3]).tolist()}})
    return walls


def _slot_cell(gap_m, samples=29):
    """(the workcell check of the slot of :func:`_slot`, the one without it, the camera's
    slide Y (samples, 6) 14 cm along its own y through the slot, Y_start, the scenario)."""
    paper = load_scenario("paper")
    X_WT = paper.X_WT()
    X_WC_i, X_WC_d = X_WT @ paper.X_TC_initial(), X_WT @ paper.X_TD()
    kin = ArmKinematics(paper.robot.X_WBase.X())
    initial, desired = solve_task_poses(kin, paper.robot, X_WC_i, X_WC_d)
    recon, _ = reconstruct_task(paper, paper.desired_image(), paper.initial_image())
    marks = reconstructed_marks_D(recon, paper.camera.intrinsics().K)
    p_DC = kin.displacement(desired.q, initial.q)[:3, 3]
    Y_start = np.concatenate([recon.t, _thetau(recon.R_DC)])
    free = WorkcellCheck(paper, kin, initial.q, X_WC_i, marks, p_DC)
    d_star = free.placement(Y_start)[0]
    slide = np.linspace(0.0, 0.14, samples)  # metres along the camera's y
    Y = np.array([np.concatenate([(recon.t * d_star + recon.R_DC @ [0.0, dy, 0.0]) / d_star,
                                  Y_start[3:]]) for dy in slide])
    X_WC, _ = free._placed(Y, Y_start, d_star)
    s = with_overrides(paper, **{"workcell.obstacles": _slot(X_WC[len(Y) // 2], gap_m)})
    cell = WorkcellCheck(s, kin, initial.q, X_WC_i, marks, p_DC)
    assert cell.placement(Y_start)[0] == pytest.approx(d_star)  # the ends are clear
    return cell, free, Y, Y_start, s


@pytest.mark.parametrize("gap_m, clear", [(0.03, True), (0.012, False)])
def test_a_path_through_a_slot_is_kept_when_wider_than_the_clearance(gap_m, clear):
    """The camera slides 14 cm along its own y through a slot between two walls beside its
    body: with 3 cm between the body and each wall (the planning clearance is 2 cm) the
    path clears the cell; with 1.2 cm the arm's check refuses it as a collision. Drake's
    smallest distance of the arm to the walls (its wrist housing or camera body) is found
    at the slot, is at most the body's gap, and decides: above the clearance, kept."""
    cell, _, Y, Y_start, s = _slot_cell(gap_m)
    verdict = cell.path_verdict(Y, Y_start)
    nearest = cell.clearance_along(Y, Y_start)
    assert nearest[1].endswith("to world") and abs(nearest[2] - 14) <= 2  # a wall, at the slot
    assert nearest[0] <= gap_m + 1e-9  # the camera body is gap_m from a wall, or nearer
    assert (nearest[0] > s.workcell.planning_clearance_m) == clear
    if clear:
        assert verdict is None and cell.configurations_ok(Y, Y_start).all()
    else:
        assert verdict is not None and verdict[0] == "collision"
        assert not cell.configurations_ok(Y[14:15], Y_start).any()


def test_several_paths_asked_at_once_get_each_paths_own_answer():
    """configurations_ok asked several paths in one call (``starts``: densely sampled
    stretches of the slide through a slot too narrow for the camera, its samples a fraction
    of the thinning spacings apart, and configurations alone) answers each row as the path
    it belongs to, asked alone, does: those in the slot refused, the others kept."""
    cell, _, Y, Y_start, _ = _slot_cell(0.012, samples=601)
    # stretches ending clear of the slot, each followed by a configuration in it or a
    # stretch through it: asked as one path, a stretch's last rows would be judged by it
    paths = [Y[:65], Y[300:301], Y[555:], Y[300:380], Y[::37]]
    alone = np.concatenate([cell.configurations_ok(path, Y_start) for path in paths])
    starts = np.cumsum([0] + [len(path) for path in paths[:-1]])
    rows = np.concatenate(paths)
    np.testing.assert_array_equal(cell.configurations_ok(rows, Y_start, starts), alone)
    assert 0 < alone.sum() < len(alone)  # the slot refused, the rest kept
    assert (cell.configurations_ok(rows, Y_start) != alone).any()  # one path is not the same


def test_the_planned_law_threads_a_narrow_gap_between_two_walls():
    """The camera slides 10 cm along its x (and 10 cm back) between two walls beside its
    body at the path's midpoint, 3 cm from the body each side (the planning clearance is
    2 cm; the wrist housing passes nearer). The planned run converges with every mark seen,
    and at the frame nearest the walls the camera is between them (its centre within the
    gap, its body at the walls' depth), a wall the nearest geometry within the gap (Drake's
    distance query), and the arm never within the run's collision clearance."""
    gap_m = 0.03
    paper = load_scenario("paper")
    s0 = with_overrides(paper, **{"poses.X_TC_initial.translation_m": [0.13, 0.01, -0.6],
                                  "poses.X_TC_initial.thetau_rad": [0.0, 0.0, 0.0]})
    X_WT = s0.X_WT()
    X_mid = X_WT @ s0.X_TD()
    X_mid[:3, 3] = 0.5 * (X_mid[:3, 3] + (X_WT @ s0.X_TC_initial())[:3, 3])
    walls = []
    for name, side in (("left", -1.0), ("right", 1.0)):
        p_W = X_mid[:3, :3] @ [0.0, side * (0.02 + gap_m + 0.005), -0.025] + X_mid[:3, 3]
        walls.append({"name": name, "shape": "box", "size_m": [0.02, 0.01, 0.04],
                      "X_WO": {"translation_m": p_W.tolist(),
                               "thetau_rad": _thetau(X_mid[:3, :3]).tolist()}})
    s = with_overrides(s0, **{"workcell.obstacles": walls})
    run = run_drake(s, mode="ideal", controller="planned")
    assert run.status == "converged", run.message
    plan = run.task.plan  # stage one's path passes nearer than the planning clearance
    assert plan.stage == "global" and plan.stage_one["status"] == "collision"
    assert not np.asarray(run.log["hidden"]).any()
    p_WC = np.asarray(run.log["p_TC"]) @ X_WT[:3, :3].T + X_WT[:3, 3]
    local = (p_WC - X_mid[:3, 3]) @ X_mid[:3, :3]  # in the walls' frame (the mid camera's)
    k = int(np.argmin(np.abs(local[:, 0])))
    assert abs(local[k, 1]) < 0.02 + gap_m and abs(local[k, 2]) < 0.04, local[k]
    clearance = np.asarray(run.log["clearance_m"])
    assert clearance[k] <= gap_m + 1e-3
    assert "workcell/" in " ".join(str(b) for b in np.ravel(run.log["clearance_pair"][k]))
    assert clearance.min() > max(s.robot.collision_clearance_m,
                                 0.9 * s.workcell.planning_clearance_m)  # tracked closely


def test_a_start_beside_a_fixture_relaxes_the_padding_and_keeps_the_checks():
    """A box 1.2 cm beside the camera body at the first pose (the planning clearance is
    2 cm): the arm is still placed (reach, limits and collisions checked), its padding to
    the cell is the start's distance less END_SLACK_M, and a path that moves the camera
    1 cm toward the box is refused as a collision while one that moves it away is kept."""
    from ivs_drake.drake.workcell_check import END_SLACK_M

    paper = load_scenario("paper")
    X_WT = paper.X_WT()
    X_WC_i, X_WC_d = X_WT @ paper.X_TC_initial(), X_WT @ paper.X_TD()
    kin = ArmKinematics(paper.robot.X_WBase.X())
    initial, desired = solve_task_poses(kin, paper.robot, X_WC_i, X_WC_d)
    p_W = X_WC_i[:3, :3] @ [0.03 + 0.012 + 0.005, 0.0, -0.025] + X_WC_i[:3, 3]
    s = with_overrides(paper, **{"workcell.obstacles": [{
        "name": "fixture", "shape": "box", "size_m": [0.01, 0.02, 0.04],
        "X_WO": {"translation_m": p_W.tolist(), "thetau_rad": _thetau(X_WC_i[:3, :3]).tolist()}}]})
    recon, _ = reconstruct_task(s, s.desired_image(), s.initial_image())
    cell = WorkcellCheck(s, kin, initial.q, X_WC_i, reconstructed_marks_D(
        recon, s.camera.intrinsics().K), kin.displacement(desired.q, initial.q)[:3, 3])
    Y_start = np.concatenate([recon.t, _thetau(recon.R_DC)])
    d_star, _, _ = cell.placement(Y_start)
    assert d_star is not None
    env_padding, _ = cell.padding_m(Y_start)
    start = cell.clearance_along(Y_start[None], Y_start)
    assert start[1].endswith("to world") and start[0] <= 0.012 + 1e-9
    assert env_padding == pytest.approx(start[0] - END_SLACK_M)
    for sign, refused in ((1.0, True), (-1.0, False)):
        moved = [(recon.t * d_star + recon.R_DC @ [sign * dx, 0.0, 0.0]) / d_star
                 for dx in np.linspace(0.0, 0.01, 11)]
        Y = np.column_stack([moved, np.repeat(Y_start[None, 3:], 11, axis=0)])
        verdict = cell.path_verdict(Y, Y_start)
        assert (verdict is not None and verdict[0] == "collision") == refused, verdict


def test_the_global_stage_guards_every_pair_at_risk_of_the_true_plates():
    """The paper guards marks 5-11 against P1 only; a global path may pass where P3 comes
    between the camera and a mark behind its plane. The pairs the global stage guards are
    the scenario's and every (mark, part) pair whose mark lies behind the part's TRUE plate
    plane as the desired camera sees it (the target's geometry, which the planner never
    reads; found here from the scenario's plates)."""
    from ivs_drake.servo.planning import every_pair_at_risk

    paper = load_scenario("paper")
    recon, _ = reconstruct_task(paper, paper.desired_image(), paper.initial_image())
    true_rule = with_overrides(paper, **{"planner.guarded_pairs": "auto"})
    expected = set(paper.guarded_pair_indices()) | set(true_rule.guarded_pair_indices())
    pairs = every_pair_at_risk(paper, recon, paper.camera.intrinsics().K,
                               paper.guarded_pair_indices())
    assert set(pairs) == expected and (6, 2) in pairs  # mark 7 behind P3


def test_a_detour_round_two_drawn_obstacles_keeps_every_mark_from_every_plate():
    """Trial 27 of `campaign paper --obstacles 2` (seed 0): the global stage's detour
    passes where P3 can hide mark 7. The run converges, the true camera (ray casting of the
    plates and obstacles) seeing every mark in every frame, the arm never within the run's
    clearance of anything."""
    from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
    from ivs_drake.drake.base_placement import with_placed_base

    s, _ = trial_scenario(with_placed_base(load_scenario("paper")), 0, 27,
                          PoseRanges(obstacles=2))
    run = run_drake(s, mode="ideal", controller="planned")
    assert run.task.plan.stage == "global"
    assert (6, 2) in run.task.plan.guarded_pairs
    assert run.status == "converged", run.message
    assert not np.asarray(run.log["hidden"]).any()
    assert np.min(run.log["clearance_m"]) > s.robot.collision_clearance_m
