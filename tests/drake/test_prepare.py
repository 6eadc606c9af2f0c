"""The pre-run sequence (prepare_run) as the run, the preview and the campaigns share it:
a typed outcome (the set-up or None, the checks with the failing status), the law prepared
by the run, not by building the diagram, and the run made from its scenario's fields."""

import pytest

from ivs_drake.core import servo_law as servo
from ivs_drake.drake.diagram import make_servo_diagram
from ivs_drake.drake.prepare import prepare_run
from ivs_drake.drake.run import run_drake
from ivs_drake.drake.task_setup import exact_camera
from ivs_drake.report.metrics import run_metrics
from ivs_drake.scenario import with_overrides
from ivs_drake.scenario.run_config import apply_run_options
from ivs_drake.servo.task import servo_law


@pytest.fixture(scope="module")
def far(paper):
    """The arm's base 1.6 m from the target (a UR5e reaches 0.85 m): no pose is reachable."""
    return with_overrides(paper, **{"robot.X_WBase.translation_m": [-1.6, 0.1, 0.3]})


def test_an_unreachable_pose_leaves_no_setup_and_says_why(far):
    prepared = prepare_run(apply_run_options(far, mode="ideal"))
    assert prepared.setup is None and prepared.task is None
    assert [c.name for c in prepared.checks] == ["initial pose", "desired pose"]
    assert prepared.failed.name == "initial pose" and prepared.failed.status == "unreachable"
    assert "the arm cannot reach the initial pose" in prepared.failed.message
    run = run_drake(far, mode="ideal")
    assert run.status == "unreachable" and run.message == prepared.failed.message
    assert len(run.log["t_s"]) == 0


def test_a_complete_sequence_takes_both_images_of_an_unreachable_task(far):
    prepared = prepare_run(far, complete=True)  # the preview's: a free camera at each pose
    assert prepared.setup is None and prepared.failed.status == "unreachable"
    for which, X_TC in (("desired", far.X_TD()), ("initial", far.X_TC_initial())):
        image = prepared.images[which]
        assert image.rgba.shape == (480, 640, 4) and image.found.all()
        assert abs(image.uv - far.project_marks(X_TC)).max() < 1.0
    assert prepared.task is not None and prepared.task.plan.ok  # planned from the images
    assert prepared.verdicts == []  # no arm at the initial pose: no joint-path test


def test_the_run_prepares_the_law_the_diagram_does_not(paper, monkeypatch):
    prepared = prepare_run(apply_run_options(paper, mode="ideal", controller="planned"))
    setup = prepared.setup
    assert setup is not None and all(c.ok for c in prepared.checks)
    assert [c.name for c in prepared.checks] == ["initial pose", "desired pose",
                                                 "desired image", "initial image", "plan"]
    calls = []
    original = servo.ServoLaw.prepare
    monkeypatch.setattr(servo.ServoLaw, "prepare",
                        lambda self, references: calls.append(len(references))
                        or original(self, references))
    make_servo_diagram(prepared.scenario, law=servo_law(paper, "planned", setup.s_star,
                                                        setup.Z_star),
                       initial_uv=exact_camera(paper).view(paper.X_TC_initial()).uv,
                       trajectory=setup.task.trajectory)
    assert calls == []
    at_goal = with_overrides(paper, **{"poses.X_TC_initial": paper.to_dict()["poses"]["X_TD"]})
    run = run_drake(at_goal, mode="ideal", controller="ibvs-current")
    assert run.status == "converged" and calls == [0]  # once, by the run (no plan: none)


def test_the_run_is_its_scenarios(paper):
    """run.mode, control.law in the scenario make the run what the keywords make it."""
    at_goal = with_overrides(paper, **{"poses.X_TC_initial": paper.to_dict()["poses"]["X_TD"],
                                       "run.mode": "ideal", "control.law": "ibvs-mean"})
    run = run_drake(at_goal)
    assert run.controller == "ibvs-mean" and run.images is None  # ideal: no image rendered
    assert run.status == "converged"
    assert run_metrics(run, at_goal, mode=at_goal.run.mode, potentials=None,
                       controller=run.controller)["mode"] == "ideal"
    with pytest.raises(ValueError, match="mode must be one of 'rendered', 'ideal', "
                       "'ideal-loop', got 'drake-ideal'"):
        run_metrics(run, at_goal, mode="drake-ideal", potentials=None, controller="ibvs-mean")
