"""The planner (eqs. 1, 7, 17) on the built-in `paper` scenario: the paper's Fig. 5-7
behaviours judged by ground-truth ray casting, the straight line of attraction alone,
and the statuses of purpose-built failures."""

import dataclasses

import numpy as np
import pytest

from ivs_drake.core.planner import PLAN_STATUSES, PlannerParams, failed_plan
from ivs_drake.core.pose import planned_camera_poses
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.plan_truth import hidden_along_plan
from ivs_drake.servo.planning import plan_task

MARK_7 = 6  # 0-based index of the paper's mark 7


@pytest.fixture(scope="module")
def plans(paper):
    return {
        potentials: plan_task(paper, paper.desired_image(), paper.initial_image(), potentials)
        for potentials in ("none", "visibility", "both")
    }


def test_every_plan_reaches_the_goal_and_is_judged_on_every_constraint(plans):
    # Each plan reaches Y = 0 and is run; its status is the verdict on every constraint,
    # whatever its potentials enforce: Fig. 5 leaves the image, Fig. 6 lets P1 hide mark 7.
    expected = {"none": ("fov_exit", "border: mark"), "visibility": ("occluded", "occlusion: mark 7"),
                "both": ("converged", None)}
    for potentials, task in plans.items():
        status, violation = expected[potentials]
        assert task.plan.status == status and task.plan.ok, task.plan.message
        np.testing.assert_array_equal(task.plan.Y[-1], 0.0)
        assert task.trajectory is not None
        if violation:
            assert violation in task.plan.message and "run as asked" in task.plan.warnings[-1]
        else:
            assert task.plan.warnings == ()


def test_attraction_only_leaves_the_image_fig5(paper, plans):
    plan = plans["none"].plan
    assert plan.border_margin_px.min() < 0  # planned features leave the image
    # ...along a straight line of the camera centre (eq. 17), checked on the true poses.
    p = planned_camera_poses(paper.X_TD(), plan.Y, paper.d_star_m())[:, :3, 3]
    direction = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    offsets = (p - p[0]) - np.outer((p - p[0]) @ direction, direction)
    assert np.abs(offsets).max() < 1e-12
    assert np.all(np.diff((p - p[0]) @ direction) > 0)  # monotonic, no back and forth
    # and theta*u shrinks along its own direction too.
    thetau = plan.Y[:, 3:]
    np.testing.assert_allclose(np.cross(thetau, thetau[0]), 0.0, atol=1e-12)


def test_visibility_only_keeps_marks_in_image_but_mark7_hidden_fig6(paper, plans):
    plan = plans["visibility"].plan
    assert plan.border_margin_px.min() > 0
    hidden = hidden_along_plan(paper, plan.Y)
    assert hidden[:, MARK_7].sum() > 0
    assert not np.delete(hidden, MARK_7, axis=1).any()


def test_both_potentials_keep_every_mark_visible_fig7(paper, plans):
    plan = plans["both"].plan
    cfg = paper.planner
    assert plan.border_margin_px.min() > 0
    assert plan.occlusion_distance_px.min() > cfg.xi_px  # every guarded pair, predicted
    assert not hidden_along_plan(paper, plan.Y).any()    # ground truth: nothing hidden


def test_automatic_guarded_pairs_keep_mark_7_visible(paper):
    """guarded_pairs: auto on the paper target: the pairs found from the reconstruction are
    the target's true ones (every mark behind another part's plate, from the plates), and
    the plan they guard hides no mark along its poses placed with the true d* (ground-truth
    ray casting). Unguarded, the same field lets P1 hide mark 7 (Fig. 6)."""
    scenario = with_overrides(paper, **{"planner.guarded_pairs": "auto"})
    truth = set(scenario.guarded_pair_indices())  # from the true plates and marks
    assert {(j, 0) for j in range(4, 11)} <= truth  # the paper's own pairs, and more
    plan = _plan(scenario, method="auto")
    assert plan.status == "converged" and plan.ok, plan.message
    hidden = hidden_along_plan(scenario, plan.Y).any(axis=0)
    assert not hidden.any(), f"marks {np.flatnonzero(hidden) + 1} hidden"
    assert set(plan.guarded_pairs) == truth


def test_plan_diagnostics_are_consistent(paper, plans):
    plan = plans["both"].plan
    n = len(paper.mark_ids())
    assert plan.s.shape == (plan.iterations + 1, n, 2)
    assert plan.rho.shape == (plan.iterations + 1, n)
    # The predicted start and goal are the measured initial and desired images.
    np.testing.assert_allclose(plan.s[0], paper.initial_image(), atol=1e-6)
    np.testing.assert_allclose(plan.s[-1], paper.desired_image(), atol=1e-6)
    steps = np.linalg.norm(np.diff(plan.Y, axis=0), axis=1)
    assert steps.max() <= paper.planner.max_step_growth * paper.planner.eps + 1e-12


def _plan(scenario, potentials="both", method="potential-field"):
    return plan_task(scenario, scenario.desired_image(), scenario.initial_image(),
                     potentials, method=method).plan


@pytest.mark.parametrize("override", ["alpha", "xi"])
def test_goal_inside_an_influence_zone_is_accepted_and_reached(paper, override):
    # Influence zones wider than the desired image's own margin (alpha) or its smallest
    # guarded distance (xi + l): the goal lies inside them; the paper's goal check refused
    # it, the relaxed thresholds accept it and stage one reaches it. (The wider visibility
    # zone turns the camera farther: P1 is seen at up to 75.2 deg, so the facing limit,
    # which no potential guards, is raised to 80 deg here.)
    plan = _plan(paper)
    value = ({"planner.alpha_px": float(plan.border_margin_px[-1]) + 5.0} if override == "alpha"
             else {"planner.xi_px": float(plan.occlusion_distance_px[-1].min()) - 10.0})
    value["planner.constraints.max_view_angle_deg"] = 80.0
    scenario = with_overrides(paper, **value)
    relaxed = _plan(scenario)
    assert relaxed.status == "converged", relaxed.message
    np.testing.assert_allclose(relaxed.s[-1], paper.desired_image(), atol=1e-6)
    assert relaxed.border_margin_px.min() > 0
    assert not hidden_along_plan(scenario, relaxed.Y).any()


def test_start_with_a_mark_hidden(paper):
    # Camera on the line from mark 7 through P1: mark 7 is behind P1 from the start.
    from ivs_drake.core.pose import look_at
    from ivs_drake.core.rotation import thetau_from_rotation

    p_TM = paper.p_TM()
    X = look_at(-5.0 * p_TM[MARK_7], p_TM.mean(axis=0))
    scenario = with_overrides(paper, **{
        "poses.X_TC_initial.translation_m": X[:3, 3].tolist(),
        "poses.X_TC_initial.thetau_rad": thetau_from_rotation(X[:3, :3]).tolist()})
    assert hidden_along_plan(scenario, _plan(scenario, "none").Y)[0, MARK_7]
    plan = _plan(scenario)
    assert plan.status == "occluded" and "initial image" in plan.message


def test_stall_is_reported_as_local_minimum(paper):
    # A stall test that every window fails (net displacement < 1.0 * the path length over
    # the window unless the path is exactly straight): the escapes are tried, then the plan
    # ends local_minimum.
    plan = _plan(with_overrides(paper, **{"planner.stall.fraction": 1.0}))
    assert plan.status == "local_minimum" and "stalled" in plan.message
    assert plan.escapes == paper.planner.escape.max_attempts
    assert np.linalg.norm(plan.Y[-1]) > paper.planner.eps


def test_timeout(paper):
    plan = _plan(with_overrides(paper, **{"planner.max_steps": 10}))
    assert plan.status == "timeout" and plan.iterations == 10


def test_the_scenarios_planner_section_is_what_the_planner_uses(paper, monkeypatch):
    # Every tunable parameter of the potential field (core PlannerParams, the nested stall
    # test and escape included), overridden in the scenario, reaches plan_path as it is; so
    # does the path constraints' relax_tolerance_px, in plan_path's task.
    seen = []

    def plan_path(recon, K, params, task):  # records what it is given, plans nothing
        seen.append((params, task))
        return failed_plan("timeout", "stopped by the test", len(paper.mark_ids()), 0)

    monkeypatch.setattr("ivs_drake.servo.planning.plan_path", plan_path)
    names = list(_leaves(PlannerParams))
    assert "escape.gain_factor" in names and len(names) == 15
    for name in [*names, "constraints.relax_tolerance_px"]:
        value = _get(paper.planner, name)
        changed = with_overrides(paper, **{f"planner.{name}": value + 1 if isinstance(value, int)
                                           else value * 1.5})
        plan_task(changed, paper.desired_image(), paper.initial_image(),
                  method="potential-field")
        params, task = seen.pop()
        used = (task.relax_tolerance_px if name == "constraints.relax_tolerance_px"
                else _get(params, name))
        assert used == _get(changed.planner, name) != value, name


def _leaves(cls, prefix=""):
    """The dotted names of the fields of dataclass cls, nested dataclasses expanded."""
    for field in dataclasses.fields(cls):
        if dataclasses.is_dataclass(field.default):
            yield from _leaves(type(field.default), f"{prefix}{field.name}.")
        else:
            yield prefix + field.name


def _get(obj, dotted: str):
    for name in dotted.split("."):
        obj = getattr(obj, name)
    return obj


def test_statuses_are_documented(plans):
    assert {task.plan.status for task in plans.values()} <= set(PLAN_STATUSES)


def test_pure_rotation_is_a_reconstruction_failure_not_an_exception(paper):
    from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation

    X_TD = paper.X_TD()
    R = X_TD[:3, :3] @ rotation_from_thetau([0.0, 0.0, 0.2])  # turn about the optical axis
    spun = with_overrides(paper, **{
        "poses.X_TC_initial.translation_m": X_TD[:3, 3].tolist(),
        "poses.X_TC_initial.thetau_rad": thetau_from_rotation(R).tolist()})
    task = plan_task(spun, spun.desired_image(), spun.initial_image())
    assert task.plan.status == "reconstruction_failed" and "pure rotation" in task.plan.message
    assert task.recon is None and task.trajectory is None and task.plan.iterations == 0


@pytest.mark.parametrize("potentials", ["visibility", "both"])
def test_skipping_the_dense_check_of_clear_steps_keeps_the_path(paper, plans, monkeypatch,
                                                               potentials):
    """Stage one skips a step's dense check when both ends are clear of the barriers by the
    marks' move (core.planner._Model.clear): the same path, step for step, as with every
    step checked densely."""
    from ivs_drake.core import planner

    skipped = []
    clear = planner._Model.clear
    monkeypatch.setattr(planner._Model, "clear",
                        lambda self, a, b: skipped.append(clear(self, a, b)) or False)
    dense = plan_task(paper, paper.desired_image(), paper.initial_image(), potentials).plan
    assert any(skipped)  # the shortcut would have been taken
    assert dense.status == plans[potentials].plan.status
    np.testing.assert_array_equal(dense.Y, plans[potentials].plan.Y)


def test_long_steps_are_halved_at_the_barriers(paper):
    """With steps ten times the paper's (eps 0.1, no growth) a step can jump a barrier's wall:
    the dense check halves it, and the path still reaches the goal meeting every constraint
    (status converged), nothing hidden by the ground truth."""
    scenario = with_overrides(paper, **{"planner.eps": 0.1, "planner.max_step_growth": 1.0})
    plan = plan_task(scenario, scenario.desired_image(), scenario.initial_image(), "both",
                     method="potential-field").plan
    assert plan.status == "converged", plan.message
    assert not hidden_along_plan(scenario, plan.Y).any()


def test_deferred_dense_checks_give_the_path_of_checking_each_step_at_once(paper, plans,
                                                                           monkeypatch):
    """Stage one checks its steps densely in batches (core.planner.DEFERRED_CHECKS) and
    takes a step that fails again, halved, from where it was: the path step for step of
    checking each step as it is taken, here with a dense check that also refuses every long
    step in the middle third of the path (so that batches fail and steps are taken again)."""
    from ivs_drake.core import path_constraints, planner

    norm_i = np.linalg.norm(plans["both"].plan.Y[0])
    eps = paper.planner.eps
    refused = []

    def stricter(Y_a, Y_b):
        """True where a segment is refused on top of the constraints."""
        Y_a, Y_b = np.atleast_2d(Y_a), np.atleast_2d(Y_b)
        middle = np.abs(np.linalg.norm(Y_b, axis=1) / norm_i - 0.5) < 1 / 6
        return middle & (np.linalg.norm(Y_b - Y_a, axis=1) > 1.5 * eps)

    one, many = path_constraints.PathConstraints.segment_ok, path_constraints.PathConstraints.segments_ok
    monkeypatch.setattr(path_constraints.PathConstraints, "segment_ok", lambda self, a, b: (
        refused.append(bool(stricter(a, b)[0])) or (one(self, a, b) and not stricter(a, b)[0])))
    monkeypatch.setattr(path_constraints.PathConstraints, "segments_ok", lambda self, a, b: (
        many(self, a, b) & ~stricter(a, b)))
    deferred = plan_task(paper, paper.desired_image(), paper.initial_image(), "both").plan
    retaken = sum(refused)
    safe_step = planner._Model.safe_step
    monkeypatch.setattr(planner._Model, "safe_step",
                        lambda self, Y, uv, step, defer=False: safe_step(self, Y, uv, step))
    refused.clear()
    at_once = plan_task(paper, paper.desired_image(), paper.initial_image(), "both").plan
    assert retaken > 0 and sum(refused) > 0  # steps were refused, and taken again
    assert deferred.status == at_once.status == "converged", deferred.message
    assert len(deferred.Y) > len(plans["both"].plan.Y)  # the refused steps were halved
    np.testing.assert_array_equal(deferred.Y, at_once.Y)
    np.testing.assert_array_equal(deferred.occlusion_distance_px, at_once.occlusion_distance_px)
