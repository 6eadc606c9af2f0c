"""The global planning stage on hard cases built from failing campaign trials (the default
campaign's seed 11: the paper's potential field stalls there), judged by ground truth: the
planned poses placed with the true d*, the true camera, ray casting and the plates' faces."""

import numpy as np
import pytest

from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
from ivs_drake.core.global_planner import other_form, resample, rrt_connect
from ivs_drake.core.path_constraints import PathConstraints
from ivs_drake.core.pose import make_pose, planned_camera_poses
from ivs_drake.core.prediction import Y_of
from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.plan_truth import hidden_along_plan
from ivs_drake.servo.planning import constraint_params, plan_task
from ivs_drake.servo.true_camera import TrueCamera

#: Trials of `ivs-drake campaign paper --seed 11` where stage one ends in a local minimum
#: (rolls of -146 and +109 degrees).
STALLED_TRIALS = (0, 8)


def _trial(paper, trial):
    scenario, _ = trial_scenario(paper, 11, trial, PoseRanges())
    camera = TrueCamera(scenario)
    return scenario, camera.view(scenario.X_TD()).uv, camera.view(scenario.X_TC_initial()).uv


def _assert_safe_by_ground_truth(scenario, Y):
    """Every planned pose, placed with the true d*: nothing hidden, every mark inside the
    image by the border margin (less 2 px: the reconstruction is exact, the path is checked
    at 1 px steps), every plate seen from its front within the largest view angle."""
    camera = TrueCamera(scenario)
    c = scenario.planner.constraints
    start = camera.view(scenario.X_TC_initial())
    for k, X_TC in enumerate(planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m())):
        view = camera.view(X_TC)
        assert not view.hidden.any(), f"pose {k}: marks {np.flatnonzero(view.hidden) + 1} hidden"
        assert (view.depth > 0).all()
        assert view.margin_px.min() >= min(c.border_margin_px, start.margin_px.min()) - 2.0, k
        assert view.view_cos.min() > 0, f"pose {k}: a plate seen from behind"
        assert view.view_angle_deg <= max(c.max_view_angle_deg, start.view_angle_deg) + 1.0


@pytest.mark.parametrize("trial", STALLED_TRIALS)
def test_global_stage_finds_a_safe_path_where_the_field_stalls(paper, trial):
    scenario, s_star, s_initial = _trial(paper, trial)
    stage_one = plan_task(scenario, s_star, s_initial, method="potential-field").plan
    assert stage_one.status == "local_minimum", stage_one.message
    plan = plan_task(scenario, s_star, s_initial).plan  # auto
    assert plan.ok and plan.stage == "global", plan.message
    assert plan.stage_one["status"] == "local_minimum"
    assert plan.global_stage["method"] == "rrt-connect" and plan.global_stage["iterations"] > 0
    assert plan.check.ok and all(m > 0 for m in plan.check.margins.values() if m is not None)
    np.testing.assert_array_equal(plan.Y[-1], 0.0)
    np.testing.assert_allclose(plan.s[-1], s_star, atol=1e-6)
    steps = np.linalg.norm(np.diff(plan.Y, axis=0), axis=1)
    assert steps.max() <= scenario.planner.eps + 1e-9
    _assert_safe_by_ground_truth(scenario, plan.Y)


def test_the_global_stage_guards_the_marks_a_plate_would_hide(past_p1):
    """From a start of PAST_P1_POSES the straight path lets P1 hide a mark (truth: ray casting
    from the true poses on it) with every mark in the image: a search without the guarded
    pairs takes that way (its path hides the mark, by the same ground truth); the global
    stage, guarding them, finds a path that hides none and keeps every constraint."""
    scenario = past_p1.scenario
    hidden = hidden_along_plan(scenario, np.linspace(past_p1.Y_true, 0.0, 400)).any(axis=0)
    assert np.flatnonzero(hidden).tolist() == [past_p1.mark]
    camera = TrueCamera(scenario)
    s_star, s_initial = camera.view(scenario.X_TD()).uv, camera.view(scenario.X_TC_initial()).uv
    task = plan_task(scenario, s_star, s_initial, method="global")
    g, K, Y_start = scenario.planner.global_stage, scenario.camera.intrinsics().K, Y_of(task.recon)
    unguarded = PathConstraints(task.recon, K, constraint_params(
        scenario, None, [], g.buffer_px, g.buffer_deg), Y_start)
    free = rrt_connect(unguarded, Y_start, g, eps=scenario.planner.eps, seed=g.seed)
    assert free.Y is not None and hidden_along_plan(scenario, free.Y)[:, past_p1.mark].any()
    plan = task.plan
    assert plan.ok and plan.stage == "global", plan.message
    _assert_safe_by_ground_truth(scenario, plan.Y)


def test_the_global_stage_path_is_followed_in_the_closed_loop(paper):
    scenario, _, _ = _trial(paper, STALLED_TRIALS[0])
    run = run_ideal(scenario, "planned")
    assert run.status == "converged", run.message
    assert run.task.plan.stage == "global"
    assert not run.log["hidden"].any() and run.log["border_margin_px"].min() > 0
    assert run.max_tracking_error_px < 5.0


def test_global_alone_on_the_paper_case(paper):
    plan = plan_task(paper, paper.desired_image(), paper.initial_image(), method="global").plan
    assert plan.ok and plan.stage == "global" and plan.stage_one is None
    _assert_safe_by_ground_truth(paper, plan.Y)


def test_the_same_seed_gives_the_same_path(paper):
    scenario, s_star, s_initial = _trial(paper, STALLED_TRIALS[1])
    a, b = (plan_task(scenario, s_star, s_initial, method="global").plan for _ in range(2))
    np.testing.assert_array_equal(a.Y, b.Y)


def test_a_refused_path_is_searched_again_and_its_reason_kept(paper):
    calls = []

    def refuse_everything(Y):
        calls.append(len(Y))
        return ("joint_limit", "the arm cannot follow the plan: wrist 3 beyond its limit")

    scenario = with_overrides(paper, **{"planner.global_stage.restarts": 2})
    plan = plan_task(scenario, paper.desired_image(), paper.initial_image(),
                     accept=refuse_everything).plan
    # stage one's path, then one path per search (1 + 2 restarts), each refused
    assert len(calls) == 4 and plan.status == "joint_limit"
    assert "wrist 3" in plan.message and plan.stage_one["status"] == "joint_limit"


@pytest.mark.parametrize("roll_deg", [175.0, -175.0])
def test_a_175_degree_rotation_about_the_optical_axis_converges(roll_deg):
    base = load_scenario("rotation170")
    X_TD = base.X_TD()
    X_DC = make_pose(rotation_from_thetau([0.0, 0.0, np.radians(roll_deg)]),
                     [-0.0276, 0.0124, -0.0129])
    X_TC = X_TD @ X_DC
    scenario = with_overrides(base, **{
        "poses.X_TC_initial.translation_m": X_TC[:3, 3].tolist(),
        "poses.X_TC_initial.thetau_rad": thetau_from_rotation(X_TC[:3, :3]).tolist()})
    run = run_ideal(scenario, "planned")
    assert run.status == "converged", run.message
    assert not run.log["hidden"].any() and run.log["border_margin_px"].min() > 0
    assert np.linalg.norm(run.log["p_TC"][-1] - X_TD[:3, 3]) < 2e-3


def test_other_form_is_the_same_rotation_and_resample_keeps_the_ends():
    Y = np.array([0.1, -0.2, 0.3, 0.4, -1.0, 2.0])
    Z = other_form(Y)
    np.testing.assert_allclose(rotation_from_thetau(Y[3:]), rotation_from_thetau(Z[3:]),
                               atol=1e-12)
    assert np.linalg.norm(Z[3:]) == pytest.approx(2 * np.pi - np.linalg.norm(Y[3:]))
    path = np.array([Y, 0.5 * Y, np.zeros(6)])
    dense = resample(path, 0.01)
    np.testing.assert_array_equal(dense[[0, -1]], path[[0, -1]])
    assert np.linalg.norm(np.diff(dense, axis=0), axis=1).max() <= 0.01 + 1e-12


def test_the_global_stage_keeps_to_the_robots_reach(paper):
    """A reach test given to plan_task (here: the camera never farther back than half the
    unconstrained path's deepest retreat, t_z in d* units, -z of D) holds at every
    configuration of the global path, and it is asked with the reconstruction's start."""
    scenario, s_star, s_initial = _trial(paper, STALLED_TRIALS[0])
    free = plan_task(scenario, s_star, s_initial, method="global").plan
    bound = 0.5 * free.Y[:, 2].min()
    assert free.ok and bound < -0.05  # the free path retreats: the test has work to do
    starts = []

    def reachable(Y, Y_start):
        starts.append(Y_start)
        return Y[:, 2] >= bound

    plan = plan_task(scenario, s_star, s_initial, method="global", reachable=reachable).plan
    assert plan.ok and plan.stage == "global", plan.message
    assert plan.Y[:, 2].min() >= bound
    np.testing.assert_allclose(starts[0][:3], plan.Y[0, :3], atol=1e-12)
    _assert_safe_by_ground_truth(scenario, plan.Y)


def test_the_samplers_cross_product_is_numpys_bit_for_bit():
    from ivs_drake.core.search_samples import cross as _cross

    rng = np.random.default_rng(4)
    for a, b in rng.normal(scale=rng.uniform(1e-3, 1e3), size=(2000, 2, 3)):
        assert np.array_equal(_cross(a, b), np.cross(a, b))


def test_the_search_budget_is_iterations_unless_a_time_limit_is_set(paper):
    """The default budget counts iterations, so a campaign's outcomes do not depend on the
    machine's load; a wall-clock limit is opt-in and named in the failure."""
    scenario, s_star, s_initial = _trial(paper, STALLED_TRIALS[0])
    assert scenario.planner.global_stage.max_time_s is None
    few = with_overrides(scenario, **{"planner.global_stage.max_iterations": 2,
                                      "planner.global_stage.restarts": 0})
    plan = plan_task(few, s_star, s_initial, method="global").plan
    assert not plan.ok and "no path in 2 iterations" in plan.message, plan.message
    assert plan.global_stage["iterations"] == 2
    timed = with_overrides(scenario, **{"planner.global_stage.max_time_s": 1e-9,
                                        "planner.global_stage.restarts": 0})
    plan = plan_task(timed, s_star, s_initial, method="global").plan
    assert not plan.ok and "no path within 1e-09 s" in plan.message, plan.message
    with pytest.raises(ValueError, match="max_time_s"):
        with_overrides(scenario, **{"planner.global_stage.max_time_s": -1.0})


def test_an_aimed_step_centres_the_marks_image_and_keeps_the_camera_centre(paper):
    """Aiming turns R_DC only, and the marks' bounding box in the image then sits at the
    image centre: projected here with K from the reconstruction's marks, not by the aim."""
    from ivs_drake.core.search_samples import Aim as _Aim

    scenario, s_star, s_initial = _trial(paper, STALLED_TRIALS[0])
    task = plan_task(scenario, s_star, s_initial, method="global")
    constraints = PathConstraints(task.recon, scenario.camera.intrinsics().K, constraint_params(
        scenario, "both", task.plan.guarded_pairs, 0.0, 0.0), Y_of(task.recon))
    aim, K = _Aim(constraints), scenario.camera.intrinsics().K
    centre = np.array([constraints.p.width_px, constraints.p.height_px]) / 2
    rng = np.random.default_rng(3)
    for Y in task.plan.Y[::10] + rng.normal(scale=[0.02] * 3 + [0.08] * 3, size=(len(
            task.plan.Y[::10]), 6)):
        aimed = aim(Y)
        np.testing.assert_array_equal(aimed[:3], Y[:3])
        X_C = (constraints.target_points() - Y[:3]) @ rotation_from_thetau(aimed[3:])
        uv = (X_C / X_C[:, 2:]) @ K.T
        box = 0.5 * (uv.min(axis=0) + uv.max(axis=0))[:2]
        assert np.abs(box - centre).max() < 0.5, (box, centre)
        assert np.linalg.norm(aimed[3:] - Y[3:]) < np.radians(30)  # the nearest form, a turn
    # a batch aims each configuration as it is aimed alone, bit for bit
    batch = task.plan.Y[::3] + rng.normal(scale=[0.05] * 3 + [0.3] * 3, size=(len(
        task.plan.Y[::3]), 6))
    assert aim.many(batch).tobytes() == np.array([aim(Y) for Y in batch]).tobytes()


def test_a_search_out_of_budget_is_grown_on_by_the_next_restart(paper):
    """A search that runs out of iterations hands its trees on: the next search (another
    seed) starts from every node the first grew, so its trees are larger than the first's,
    and the same objects."""
    scenario, s_star, s_initial = _trial(paper, STALLED_TRIALS[0])
    task = plan_task(scenario, s_star, s_initial, method="global")
    g = with_overrides(scenario, **{"planner.global_stage.max_iterations": 15}).planner
    constraints = PathConstraints(task.recon, scenario.camera.intrinsics().K, constraint_params(
        scenario, "both", task.plan.guarded_pairs, g.global_stage.buffer_px,
        g.global_stage.buffer_deg), Y_of(task.recon))
    first = rrt_connect(constraints, Y_of(task.recon), g.global_stage, eps=g.eps, seed=0)
    assert first.Y is None and first.trees is not None, first.message
    second = rrt_connect(constraints, Y_of(task.recon), g.global_stage, eps=g.eps, seed=1,
                         grown=first.trees)
    assert second.nodes > first.nodes
    fresh = rrt_connect(constraints, Y_of(task.recon), g.global_stage, eps=g.eps, seed=1)
    assert second.Y is not None or second.trees[0] is first.trees[0]
    assert fresh.nodes < second.nodes


def test_the_search_checked_ahead_is_the_search_checked_step_by_step(paper, monkeypatch):
    """rrt_connect checks the next LOOKAHEAD iterations' extensions in one batch (an
    extension whose tree has grown a nearer node since is checked anew) and a connection's
    steps a chain at a time: the same path in the same iterations as checking each step
    when it is made (LOOKAHEAD = 1), with a reach test asked several paths at once (it
    takes ``starts``) or one at a time."""
    from ivs_drake.core import global_planner

    scenario, s_star, s_initial = _trial(paper, STALLED_TRIALS[0])
    free = plan_task(scenario, s_star, s_initial, method="global").plan
    bound = 0.5 * free.Y[:, 2].min()

    def several(Y, Y_start, starts=None):
        return Y[:, 2] >= bound

    def one_at_a_time(Y, Y_start):
        return Y[:, 2] >= bound

    extend, stale = global_planner._extend, []

    def spy(tree, target, constraints, step, aim=None, checked=None):
        stale.append(checked is not None and checked.near != tree.nearest(target))
        return extend(tree, target, constraints, step, aim, checked)

    chain, chains = global_planner._chain_ahead, []

    def chain_spy(*args):
        chains.append(len(made := chain(*args)))
        return made

    monkeypatch.setattr(global_planner, "_extend", spy)
    monkeypatch.setattr(global_planner, "_chain_ahead", chain_spy)
    plans = {}
    for lookahead in (global_planner.LOOKAHEAD, 1):
        monkeypatch.setattr(global_planner, "LOOKAHEAD", lookahead)
        for name, reachable in (("several", several), ("one", one_at_a_time)):
            stale[:], chains[:] = [], []
            plans[lookahead, name] = plan_task(scenario, s_star, s_initial, method="global",
                                               reachable=reachable).plan
            if lookahead > 1:
                assert any(stale)  # some extensions checked ahead were checked anew
                assert max(chains) > 1  # connections checked a chain of steps at a time
            else:
                assert max(chains) == 1  # each step checked when it is made
    reference = plans[1, "one"]
    assert reference.ok and reference.Y[:, 2].min() >= bound, reference.message
    for plan in plans.values():
        np.testing.assert_array_equal(plan.Y, reference.Y)
        assert plan.global_stage["iterations"] == reference.global_stage["iterations"]
        assert plan.global_stage["nodes"] == reference.global_stage["nodes"]
