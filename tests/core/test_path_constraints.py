"""The path constraints (core.path_constraints), judged against the true geometry of the
`paper` target: the reconstruction's prediction, planes, view angles and guarded pairs must
match what the true camera sees, computed here from the 3D marks and poses."""

from dataclasses import replace

import numpy as np
import pytest

from ivs_drake.core.path_constraints import (
    ConstraintParams,
    PathConstraints,
    auto_guarded_pairs,
    part_planes,
)
from ivs_drake.core.polygon import signed_distances_batch, signed_distances_to_hull
from ivs_drake.core.pose import invert_pose, look_at, planned_camera_poses
from ivs_drake.core.prediction import Y_of, predict_unchecked, prediction_m_star
from ivs_drake.core.reconstruction import reconstruct
from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.servo.plan_truth import hidden_along_plan
from ivs_drake.servo.planning import constraint_params
from ivs_drake.servo.true_camera import TrueCamera


@pytest.fixture(scope="module")
def problem(paper):
    K = paper.camera.intrinsics().K
    recon = reconstruct(paper.desired_image(), paper.initial_image(), K,
                        plane_idx=paper.reference_indices())
    return paper, K, recon


def _params(scenario, **changes):
    values = {"width_px": 640, "height_px": 480, "border_margin_px": 10.0, "xi_px": 37.0,
              "min_depth_ratio": 0.05, "max_view_angle_rad": np.radians(75.0),
              "guarded_pairs": tuple(scenario.guarded_pair_indices()),
              "part_points": tuple(tuple(int(i) for i in p) for p in scenario.part_points())}
    values.update(changes)
    return ConstraintParams(**values)


def _random_camera_poses(scenario, rng, count):
    """True camera poses X_TC (count, 4, 4) looking at the marks from around the desired one."""
    centre = scenario.p_TM().mean(axis=0)
    poses = []
    for _ in range(count):
        p = scenario.X_TD()[:3, 3] + rng.uniform(-0.25, 0.25, 3)
        X = look_at(p, centre + rng.uniform(-0.05, 0.05, 3))
        R = X[:3, :3] @ rotation_from_thetau([0.0, 0.0, rng.uniform(-3.0, 3.0)])
        X[:3, :3] = R
        poses.append(X)
    return np.array(poses)


def _Y_true(scenario, X_TC) -> np.ndarray:
    """Y = [p_DC / d*; theta*u(R_DC)] of a true camera pose, with the true d*."""
    X_DC = invert_pose(scenario.X_TD()) @ X_TC
    return np.concatenate([X_DC[:3, 3] / scenario.d_star_m(), thetau_from_rotation(X_DC[:3, :3])])


def test_batched_prediction_is_the_true_projection(problem):
    scenario, K, recon = problem
    poses = _random_camera_poses(scenario, np.random.default_rng(1), 40)
    Y = np.array([_Y_true(scenario, X) for X in poses])
    uv, rho, _, _ = predict_unchecked(Y, prediction_m_star(recon, K), recon.n_star,
                                      recon.kappa, recon.rho_star, K)
    for k, X_TC in enumerate(poses):
        np.testing.assert_allclose(uv[k], scenario.project_marks(X_TC), atol=1e-3)
        Z = ((scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3])[:, 2]
        np.testing.assert_allclose(rho[k] * scenario.d_star_m(), Z, rtol=1e-6)


def test_a_long_way_round_configuration_is_the_same_pose(problem):
    _, K, recon = problem
    Y = Y_of(recon)
    theta = np.linalg.norm(Y[3:])
    Y_other = np.concatenate([Y[:3], Y[3:] * (theta - 2 * np.pi) / theta])
    m = prediction_m_star(recon, K)
    a = predict_unchecked(np.array([Y, Y_other]), m, recon.n_star, recon.kappa, recon.rho_star,
                          K)[0]
    np.testing.assert_allclose(a[0], a[1], atol=1e-9)


def test_batched_hull_distances_match_the_single_hull_kernel():
    rng = np.random.default_rng(2)
    for m in (2, 3, 4, 6):
        points = rng.normal(scale=50.0, size=(30, m, 2))
        q = rng.normal(scale=70.0, size=(30, 5, 2))
        got = signed_distances_batch(q, points)
        for k in range(30):
            np.testing.assert_allclose(got[k], signed_distances_to_hull(q[k], points[k])[0],
                                       atol=1e-9)
    square = np.array([[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]])
    got = signed_distances_batch(np.array([[[5.0, 2.0], [13.0, 14.0], [5.0, 5.0]]]), square)
    np.testing.assert_allclose(got[0], [-2.0, 5.0, -5.0])


def test_part_planes_are_the_plates_planes(problem):
    scenario, K, recon = problem
    normals, _, has_plane = part_planes(recon, K, _params(scenario).part_points)
    assert has_plane.all()
    R_DT = invert_pose(scenario.X_TD())[:3, :3]
    for (vertices, normal_T), n_D in zip(scenario.plates(), normals):
        # Outward plate normals point toward the cameras, as the fitted ones must.
        assert np.degrees(np.arccos(np.clip(n_D @ (R_DT @ normal_T), -1, 1))) < 1e-4


def test_view_angles_and_back_faces_match_the_true_geometry(problem):
    scenario, K, recon = problem
    constraints = PathConstraints(recon, K, _params(scenario), Y_of(recon))
    rng = np.random.default_rng(3)
    poses = _random_camera_poses(scenario, rng, 60)
    angles = constraints.values(np.array([_Y_true(scenario, X) for X in poses]))["facing"]
    owner, normals = scenario.mark_part_index(), [n for _, n in scenario.plates()]
    seen_from_behind = 0
    for k, X_TC in enumerate(poses):
        ray = X_TC[:3, 3] - scenario.p_TM()
        cos = np.einsum("ij,ij->i", ray, np.array([normals[p] for p in owner]))
        true = np.degrees(np.arccos(cos / np.linalg.norm(ray, axis=1)))
        np.testing.assert_allclose(np.degrees(angles[k]), true, atol=1e-3)
        seen_from_behind += (true > 90).any()
    assert seen_from_behind > 0  # the sample includes plates seen from their backs


def test_automatic_guarded_pairs_on_the_paper_target(problem):
    scenario, K, recon = problem
    pairs = set(auto_guarded_pairs(recon, K, _params(scenario).part_points))
    # Ground truth: mark j behind the plane of another part's plate, from the target.
    truth = set()
    for p, (vertices, normal) in enumerate(scenario.plates()):
        for j, p_TM in enumerate(scenario.p_TM()):
            if scenario.mark_part_index()[j] != p and normal @ (p_TM - vertices.mean(0)) < 0:
                truth.add((j, p))
    assert pairs == truth
    # The paper guards marks 5-11 against P1 (the reference plane, nearest the camera).
    assert {(j, 0) for j in range(4, 11)} <= pairs


def test_the_straight_line_of_fig5_leaves_the_image(problem):
    scenario, K, recon = problem
    constraints = PathConstraints(recon, K, _params(scenario), Y_of(recon))
    check = constraints.check_path(np.linspace(Y_of(recon), 0.0, 50))
    assert not check.ok and check.violation.startswith("border: mark ")
    assert check.smallest["border"] < 0 and check.margins["border"] < 0
    # ...which the paper's Fig. 5 (attraction only) does not enforce: depth only.
    depth_only = PathConstraints(recon, K, _params(scenario, active=("depth",)), Y_of(recon))
    assert depth_only.check_path(np.linspace(Y_of(recon), 0.0, 50)).ok


def test_a_two_point_path_is_judged_between_its_points(problem):
    """The straight segment from the start to the goal, given by its two end points only:
    both are valid, the segment between them (Fig. 5's line) takes a mark out of the image
    (truth: the true camera on the line, placed with the true d*), and check_path refuses it
    for the border."""
    scenario, K, recon = problem
    constraints = PathConstraints(recon, K, _params(scenario), Y_of(recon))
    Y = np.array([Y_of(recon), np.zeros(6)])
    assert constraints.feasible(Y).all()
    line = np.linspace(_Y_true(scenario, scenario.X_TC_initial()), 0.0, 200)
    camera = TrueCamera(scenario)
    margins = [camera.view(X).margin_px.min()
               for X in planned_camera_poses(scenario.X_TD(), line, scenario.d_star_m())]
    assert margins[0] > 0 and margins[-1] > 0 and min(margins) < 0
    check = constraints.check_path(Y)
    assert not check.ok and check.violation.startswith("border"), check.violation
    assert check.samples > 2


def test_a_two_point_path_past_a_plate_is_refused(past_p1):
    """The straight segment from a start of PAST_P1_POSES to the goal, given by its two end
    points only: both are valid, P1 hides a mark on the segment (truth: ray casting from the
    true poses on the line), and check_path refuses it for occlusion."""
    scenario = past_p1.scenario
    K = scenario.camera.intrinsics().K
    recon = reconstruct(scenario.desired_image(), scenario.initial_image(), K,
                        plane_idx=scenario.reference_indices())
    constraints = PathConstraints(recon, K, _params(scenario), Y_of(recon))
    Y = np.array([Y_of(recon), np.zeros(6)])
    assert constraints.feasible(Y).all()
    hidden = hidden_along_plan(scenario, np.linspace(past_p1.Y_true, 0.0, 400))
    assert not hidden[[0, -1]].any()
    assert np.flatnonzero(hidden.any(axis=0)).tolist() == [past_p1.mark]
    check = constraints.check_path(Y)
    assert not check.ok and check.violation.startswith("occlusion"), check.violation
    assert not check.violations["border"] and not check.violations["facing"]


def test_dense_check_moves_no_mark_more_than_the_step(problem):
    scenario, K, recon = problem
    constraints = PathConstraints(recon, K, _params(scenario, check_step_px=0.5), Y_of(recon))
    dense = constraints.densify(np.array([Y_of(recon), np.zeros(6)]))
    uv = predict_unchecked(dense, prediction_m_star(recon, K), recon.n_star, recon.kappa,
                           recon.rho_star, K)[0]
    assert np.linalg.norm(np.diff(uv, axis=0), axis=2).max() <= 0.5 + 1e-9
    np.testing.assert_array_equal(dense[[0, -1]], [Y_of(recon), np.zeros(6)])


def test_a_start_inside_a_threshold_is_accepted_and_relaxed_only_near_it(problem):
    scenario, K, recon = problem
    start_margin = float(np.min([scenario.initial_image(), [640, 480] -
                                 scenario.initial_image()]))
    params = _params(scenario, border_margin_px=start_margin + 20.0, relax_distance=0.2)
    constraints = PathConstraints(recon, K, params, Y_of(recon))
    Y = Y_of(recon)
    assert constraints.feasible(Y[None])[0]  # the start itself
    slack = constraints.slack(Y[None])["border"].min()
    assert slack == pytest.approx(params.relax_tolerance_px, abs=1e-9)
    # Beyond relax_distance the nominal margin holds: the start image would fail it.
    far = constraints.slack(Y[None])["border"]
    assert far.shape == (1, 11)
    moved = Y + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.25])  # 0.25 rad about the optical axis
    raw = constraints.values(moved[None])["border"].min()
    assert constraints.slack(moved[None])["border"].min() == pytest.approx(
        raw - params.border_margin_px, abs=1e-9)


def test_bad_parameters_are_refused(paper):
    with pytest.raises(ValueError, match="max_view_angle_rad"):
        _params(paper, max_view_angle_rad=2.0)
    with pytest.raises(ValueError, match="unknown constraints"):
        _params(paper, active=("border", "beauty"))
    with pytest.raises(ValueError, match="check_step_px"):
        _params(paper, check_step_px=0.0)


def test_a_path_past_a_plate_seen_from_behind_fails_the_facing_constraint(problem):
    scenario, K, recon = problem
    constraints = PathConstraints(recon, K, _params(scenario, active=("facing",)), Y_of(recon))
    rng = np.random.default_rng(4)
    for X_TC in _random_camera_poses(scenario, rng, 200):
        ray = X_TC[:3, 3] - scenario.p_TM()
        normals = np.array([scenario.plates()[p][1] for p in scenario.mark_part_index()])
        if (np.einsum("ij,ij->i", ray, normals) < 0).any():  # truth: a plate from behind
            break
    else:
        pytest.fail("no pose sees a plate from behind")
    Y_back = _Y_true(scenario, X_TC)
    check = constraints.check_path(np.array([Y_of(recon), Y_back, np.zeros(6)]))
    assert not check.ok and check.violation.startswith("facing: mark ")
    assert np.degrees(check.smallest["facing"]) > 90.0


def _true_view_angles_deg(scenario, X_TC) -> np.ndarray:
    """(n,) angle between each mark's TRUE plate normal and its ray to the camera at X_TC."""
    ray = X_TC[:3, 3] - scenario.p_TM()
    normals = np.array([scenario.plates()[p][1] for p in scenario.mark_part_index()])
    cos = np.einsum("ij,ij->i", ray, normals) / np.linalg.norm(ray, axis=1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.parametrize("seen", ["obliquely", "from behind"])
def test_a_part_seen_beyond_the_largest_view_angle_is_refused_for_facing(problem, seen):
    """The scenario's own constraints (potentials both): a configuration from which a plate is
    seen beyond max_view_angle_deg (or from its back), by the true plate normals, while every
    other constraint holds there, is infeasible and check_path names facing; its largest
    view angle is the true one."""
    scenario, K, recon = problem
    task = constraint_params(scenario, None, scenario.guarded_pair_indices())
    constraints = PathConstraints(recon, K, task, Y_of(recon))
    others = PathConstraints(recon, K, replace(
        task, active=tuple(name for name in task.active if name != "facing")), Y_of(recon))
    limit = scenario.planner.constraints.max_view_angle_deg
    low, high = (limit + 3.0, 89.0) if seen == "obliquely" else (91.0, 180.0)
    rng = np.random.default_rng(6)
    centre = scenario.p_TM().mean(axis=0)
    for _ in range(3000):
        X_TC = look_at(centre + rng.uniform([-0.8, -0.8, -0.8], [0.8, 0.8, -0.2]),
                       centre + rng.uniform(-0.03, 0.03, 3))
        angles = _true_view_angles_deg(scenario, X_TC)
        Y = _Y_true(scenario, X_TC)[None]
        if low < angles.max() < high and others.feasible(Y)[0]:
            break
    else:
        pytest.fail(f"no pose sees a plate {seen} with the other constraints met")
    assert not constraints.feasible(Y)[0]
    check = constraints.check_path(Y)
    assert not check.ok and check.violation.startswith("facing"), check.violation
    assert np.degrees(check.smallest["facing"]) == pytest.approx(angles.max(), abs=1e-3)


def _definition_feasible(constraints, Y) -> np.ndarray:
    """feasible as defined: every active constraint's slack > 0 at every element."""
    ok = np.ones(len(Y), dtype=bool)
    for s in constraints.slack(Y).values():
        ok &= (s > 0).all(axis=1)
    return ok


@pytest.mark.parametrize("potentials", ["both", "visibility", "none"])
def test_feasible_fast_path_is_the_slack_definition(problem, potentials):
    """feasible tests the cheap constraints first, the costly ones only on the rows left, and
    the start/goal ramps only where the values alone do not decide: the same answer, row by
    row, as every slack > 0 (configurations near the start and goal, where the relaxed
    thresholds matter, and far away, many infeasible)."""
    from ivs_drake.core.path_constraints import ACTIVE_BY_POTENTIALS

    scenario, K, recon = problem
    Y0 = Y_of(recon)
    c = PathConstraints(recon, K, _params(scenario, active=ACTIVE_BY_POTENTIALS[potentials]),
                        Y0)
    rng = np.random.default_rng(11)
    lam = rng.uniform(0, 1, (400, 1))
    Y = np.concatenate([lam * Y0 + rng.normal(scale=0.05, size=(400, 6)),   # along the path
                        Y0 + rng.normal(scale=0.01, size=(100, 6)),       # at the start
                        rng.normal(scale=0.01, size=(100, 6)),            # at the goal
                        rng.normal(scale=0.5, size=(200, 6))])            # far: many fail
    expected = _definition_feasible(c, Y)
    assert 0 < expected.sum() < len(Y)
    assert np.array_equal(c.feasible(Y), expected)
    assert [bool(c.feasible(y[None])[0]) for y in Y[::10]] == list(expected[::10])
    for a, b in zip(Y[:40:2], Y[1:40:2]):  # a segment: every densified sample feasible
        assert c.segment_ok(a, b) == bool(_definition_feasible(c, c.densify([a, b])).all())


def test_check_path_reuses_the_dense_prediction(problem):
    """check_path judges the densified path on the values evaluated there (the dense
    prediction reused): the same values as evaluated afresh."""
    scenario, K, recon = problem
    Y0 = Y_of(recon)
    c = PathConstraints(recon, K, _params(scenario), Y0)
    Y = np.linspace(Y0, np.zeros(6), 7)
    check = c.check_path(Y)
    dense = c.densify(Y)
    values = c.values(dense)
    assert check.samples == len(dense)
    assert check.smallest["border"] == float(values["border"].min())
    assert check.smallest["depth"] == float(values["depth"].min())


def test_clear_ends_only_where_the_dense_check_passes(problem):
    """clear_ends (stage one's reason to skip a step's dense samples: both ends clear of the
    border and occlusion thresholds by the marks' move) holds only on segments whose every
    densified sample is feasible: planner-like short steps and long segments (where a mark
    crosses a hull or a border between two clear ends); it holds on some."""
    scenario, K, recon = problem
    Y0 = Y_of(recon)
    c = PathConstraints(recon, K, _params(scenario, active=("border", "occlusion")), Y0)

    def clear(y_a, y_b):
        ends = np.array([y_a, y_b])
        values = c.values(ends)
        uv = predict_unchecked(ends, prediction_m_star(recon, K), recon.n_star, recon.kappa,
                               recon.rho_star, K)[0]
        jump = np.linalg.norm(uv[1] - uv[0], axis=1).max()
        return c.clear_ends({name: values[name] for name in ("border", "occlusion")}, jump)

    rng = np.random.default_rng(5)
    lam = rng.uniform(0, 1, (300, 1))
    a = lam * Y0 + rng.normal(scale=0.05, size=(300, 6))
    length = np.concatenate([rng.uniform(0.005, 0.05, 200), rng.uniform(0.1, 0.6, 100)])
    direction = rng.normal(size=(300, 6))
    b = a + length[:, None] * direction / np.linalg.norm(direction, axis=1, keepdims=True)
    cleared = 0
    for y_a, y_b in zip(a, b):
        if clear(y_a, y_b):
            cleared += 1
            assert _definition_feasible(c, c.densify([y_a, y_b])).all()
    assert cleared > 5
    # the straight line start -> goal: both ends well inside and clear of P1, mark 6 leaves
    # the image halfway (the paper's Fig. 5): not clear
    values = c.values(np.array([Y0, np.zeros(6)]))
    assert (values["border"] > 25.0).all() and (values["occlusion"] > 58).all()
    assert not c.segment_ok(Y0, np.zeros(6)) and not clear(Y0, np.zeros(6))
    # only stage one's pixel constraints: with depth active too, never clear
    c_all = PathConstraints(recon, K, _params(scenario), Y0)
    assert not c_all.clear_ends(c_all.values(np.array([Y0, Y0])), 0.0)


def test_a_segment_through_the_focal_plane_is_refused_in_bounded_work():
    """A straight segment in Y along which a mark crosses the camera's focal plane (both
    ends see it in front): its image jumps without bound there; the dense check stays
    within MAX_SAMPLES samples and refuses it with the mark behind the camera."""
    from ivs_drake.campaign.sampling import with_pose
    from ivs_drake.core.global_planner import other_form
    from ivs_drake.core.path_constraints import MAX_SAMPLES, PathConstraints
    from ivs_drake.core.pose import look_at
    from ivs_drake.core.prediction import Y_of
    from ivs_drake.core.reconstruction import reconstruct
    from ivs_drake.scenario import load_scenario
    from ivs_drake.servo.planning import constraint_params

    paper = load_scenario("paper")
    scenario = with_pose(paper, look_at([-0.9, -0.1, -0.65], paper.p_TM().mean(axis=0)))
    K = scenario.camera.intrinsics().K
    recon = reconstruct(scenario.desired_image(), scenario.initial_image(), K,
                        plane_idx=scenario.reference_indices())
    constraints = PathConstraints(recon, K, constraint_params(scenario, None, []), Y_of(recon))
    segment = np.array([other_form(Y_of(recon)), np.zeros(6)])
    # the truth: the camera placed along the segment with the true d* has a mark behind it
    from ivs_drake.core.pose import planned_camera_poses
    Y = segment[0] + np.linspace(0.0, 1.0, 2001)[:, None] * (segment[1] - segment[0])
    X_TC = planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m())
    z = np.einsum("kji,knj->kni", X_TC[:, :3, :3], scenario.p_TM()[None] - X_TC[:, None, :3, 3])
    assert z[0, :, 2].min() > 0 and z[-1, :, 2].min() > 0 and z[:, :, 2].min() < 0
    assert len(constraints.densify(segment)) <= MAX_SAMPLES + 1
    check = constraints.check_path(segment)
    assert not check.ok and "behind the camera" in check.violation
    assert not constraints.segment_ok(*segment)


def test_segments_in_one_batch_get_each_segments_own_answer(problem):
    """segments_ok judges many segments in one batch: the answer segment_ok gives each, the
    robot's test asked of each segment's own samples (the same calls, in the same order)."""
    scenario, K, recon = problem
    Y0 = Y_of(recon)
    asked = []

    def reachable(Y):
        asked.append(Y.copy())
        return Y[:, 2] < 0.3 * Y0[2]  # a test the configurations near the goal fail

    rng = np.random.default_rng(3)
    lam = rng.uniform(0, 1, (60, 1))
    Y_a = lam * Y0 + rng.normal(scale=0.005, size=(60, 6))
    Y_b = Y_a + rng.normal(scale=0.02, size=(60, 6))
    met = []
    for robot in (None, reachable):
        c = PathConstraints(recon, K, _params(scenario), Y0, reachable=robot)
        alone = np.array([c.segment_ok(a, b) for a, b in zip(Y_a, Y_b)])
        asked_alone, asked[:] = list(asked), []
        batch = c.segments_ok(Y_a, Y_b)
        assert 0 < alone.sum() < len(alone)
        np.testing.assert_array_equal(batch, alone)
        assert len(asked) == len(asked_alone)
        assert all(a.tobytes() == b.tobytes() for a, b in zip(asked, asked_alone))
        met.append(alone.sum())
    assert asked and met[1] < met[0]  # the robot's test was asked, and refused some
