"""Stage one's path judged by the path constraints before it is run (servo.planning): a path
the potentials accept but a constraint refuses is not run, whatever the potential field
did, and the global stage then keeps to the constraint. Judged by ground truth: the true
camera at the planned poses placed with the true d*, the true plate normals."""

import time

import numpy as np

from ivs_drake.core.planner import plan_through
from ivs_drake.core.pose import invert_pose, planned_camera_poses
from ivs_drake.core.prediction import Y_of
from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.planning import plan_task
from ivs_drake.servo.true_camera import TrueCamera


def _true_views(scenario, Y):
    """The true camera's View at each planned configuration of Y (N, 6), with the true d*."""
    camera = TrueCamera(scenario)
    return [camera.view(X) for X in planned_camera_poses(scenario.X_TD(), Y, scenario.d_star_m())]


def _beyond_relaxation(scenario, Y) -> np.ndarray:
    """(N,) bool: the configurations of Y at least relax_distance from both ends (d*-scaled
    translation plus rotation angle), where the nominal thresholds hold (path_constraints)."""
    def angle(R):
        return np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))

    R = np.array([rotation_from_thetau(thetau) for thetau in Y[:, 3:]])
    to_goal = np.linalg.norm(Y[:, :3], axis=1) + angle(R)
    to_start = np.linalg.norm(Y[:, :3] - Y[0, :3], axis=1) + angle(R[0].T @ R)
    d = scenario.planner.constraints.relax_distance
    return (to_goal >= d) & (to_start >= d)


def test_a_stage_one_path_is_judged_between_its_samples(paper, monkeypatch):
    """A stage-one path given by two samples, the start and the goal, both valid: the straight
    segment between them takes a mark out of the image (truth: the true camera on it), and
    the plan is refused (fov_exit, not run), its check naming the border."""
    def straight(recon, K, params, task):
        return plan_through(recon, K, params, task, np.array([Y_of(recon), np.zeros(6)]),
                            "the straight segment, its two ends", time.perf_counter())

    monkeypatch.setattr("ivs_drake.servo.planning.plan_path", straight)
    X_DC = invert_pose(paper.X_TD()) @ paper.X_TC_initial()  # the true start
    Y_true = np.concatenate([X_DC[:3, 3] / paper.d_star_m(), thetau_from_rotation(X_DC[:3, :3])])
    margins = [v.margin_px.min() for v in _true_views(paper, np.linspace(Y_true, 0.0, 200))]
    assert margins[0] > 0 and margins[-1] > 0 and min(margins) < 0
    plan = plan_task(paper, paper.desired_image(), paper.initial_image(),
                     method="potential-field").plan
    assert len(plan.Y) == 2 and not plan.ok and plan.status == "fov_exit", plan.message
    assert plan.check.violation.startswith("border"), plan.check.violation


def test_a_stage_one_path_beyond_the_view_angle_is_refused_and_the_global_one_keeps_to_it(
        paper):
    """max_view_angle_deg 64 (no potential of stage one keeps to it): the paper's Fig. 7 path
    sees a plate beyond it (truth: the true camera's largest view angle away from the ends,
    where the limit is not relaxed), so it is refused for facing ("occluded", not run); the
    global stage then plans a path that keeps within it by the same ground truth."""
    limit = 64.0
    scenario = with_overrides(paper, **{"planner.constraints.max_view_angle_deg": limit})
    s_star, s_initial = scenario.desired_image(), scenario.initial_image()
    stage_one = plan_task(scenario, s_star, s_initial, method="potential-field").plan
    far = _beyond_relaxation(scenario, stage_one.Y)
    angles = np.array([v.view_angle_deg for v in _true_views(scenario, stage_one.Y)])
    assert angles[far].max() > limit + 1.0
    assert not stage_one.ok and stage_one.status == "occluded", stage_one.message
    assert stage_one.check.violation.startswith("facing"), stage_one.check.violation
    plan = plan_task(scenario, s_star, s_initial).plan
    assert plan.ok and plan.stage == "global", plan.message
    assert plan.stage_one["status"] == "occluded"
    views = _true_views(scenario, plan.Y)
    angles = np.array([v.view_angle_deg for v in views])
    assert angles[_beyond_relaxation(scenario, plan.Y)].max() <= limit
    assert not any(v.hidden.any() for v in views)
