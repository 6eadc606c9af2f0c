"""ivs-drake preview: the rendered images and the verdicts of a run's checks before it moves,
on a safe scenario and on unsafe ones, through the Python function and the command line."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from ivs_drake.core.rotation import thetau_from_rotation
from ivs_drake.drake.preview import FAIL, PASS, SKIP, WARN, preview_task
from ivs_drake.report.preview_figures import write_preview
from ivs_drake.scenario import load_scenario, scenario_from_dict

CHECKS = ["initial pose", "desired pose", "desired image", "initial image", "reconstruction",
          "plan", "constraints", "joint path"]
PNG = b"\x89PNG\r\n\x1a\n"


def ivs_drake(*args):
    return subprocess.run([sys.executable, "-m", "ivs_drake", *map(str, args)],
                          capture_output=True, text=True, timeout=600, check=False)


def _edited(edit) -> dict:
    data = load_scenario("paper").to_dict()
    edit(data)
    return data


def _far_base(data):  # the arm's base 1.6 m from the target: neither pose is reachable
    data["robot"]["X_WBase"]["translation_m"] = [-1.6, 0.1, 0.3]


def _rolled(degrees):
    """The paper's initial pose turned by `degrees` more about its optical axis."""
    def edit(data):
        X = load_scenario("paper").X_TC_initial()
        c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
        R = X[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        data["poses"]["X_TC_initial"]["thetau_rad"] = thetau_from_rotation(R).tolist()
    return edit


@pytest.fixture(scope="module")
def paper_preview(paper):
    return preview_task(paper)


def test_paper_is_ready_and_every_check_passes(paper, paper_preview, tmp_path):
    p = paper_preview
    assert [c.name for c in p.checks] == CHECKS
    assert p.ready and p.reason == ""
    assert all(c.verdict in (PASS, WARN) for c in p.checks), p.lines()
    for name in CHECKS[:-1]:  # the joint path may warn about another d* (not a failure)
        assert p.check(name).verdict == PASS, p.check(name).line()
    # the images are the true camera's renders: every mark found where it projects
    for which, X_TC in (("initial", paper.X_TC_initial()), ("desired", paper.X_TD())):
        assert p.images[which].shape == (480, 640, 4) and p.found[which].all()
        assert np.abs(p.features[which] - paper.project_marks(X_TC)).max() < 1.0
    recon = p.task.recon
    assert recon.rms_reprojection_px < 0.5
    assert f"{recon.rms_reprojection_px:.3f} px RMS" in p.check("reconstruction").figure
    plan = p.task.plan
    assert plan.ok and plan.stage == "potential_field"
    assert all(margin > 0 for margin in plan.check.margins.values())
    expected = p.task.trajectory.duration_s + paper.control.converged_hold_s
    assert f"about {expected:.1f} s" in p.check("plan").figure
    assert p.check("plan").data["expected_run_s"] == pytest.approx(expected)
    assert "border +" in p.check("constraints").figure
    assert "planned path" in p.check("joint path").figure or \
        p.check("joint path").verdict == WARN

    paths = write_preview(paper, p, tmp_path)
    for which in ("initial", "desired"):
        assert paths[which].read_bytes()[:8] == PNG and paths[which].stat().st_size > 10_000
    report = json.loads(paths["report"].read_text())
    assert report["ready"] is True and [c["name"] for c in report["checks"]] == CHECKS
    assert report["checks"][4]["data"]["rms_reprojection_px"] == pytest.approx(
        recon.rms_reprojection_px)


def test_unenforced_border_is_a_warning_that_predicts_the_fov_exit(paper):
    """Fig. 5 (potentials none): the plan is accepted, so a run can start, but its predicted
    image leaves the border: the run ends fov_exit (docs/results.md)."""
    p = preview_task(paper, potentials="none")
    assert p.ready
    plan = p.check("plan")
    assert plan.verdict in (PASS, WARN) and p.task.plan.ok
    if p.task.plan.status != "converged":  # the plan names the constraint it breaks
        assert plan.verdict == WARN and plan.figure.startswith(p.task.plan.status)
    constraints = p.check("constraints")
    assert constraints.verdict == WARN and "fov_exit" in constraints.figure
    assert constraints.data["predicted_border_margin_px"] < 0


def test_unreachable_poses_fail_and_the_images_are_still_rendered():
    scenario = scenario_from_dict(_edited(_far_base))
    p = preview_task(scenario)
    assert not p.ready
    assert p.check("initial pose").verdict == FAIL and p.check("desired pose").verdict == FAIL
    assert p.reason.startswith("initial pose: the arm cannot reach it")
    assert p.check("joint path").verdict == SKIP
    # the free camera still sees the task: images, reconstruction and plan are checked
    assert p.found["initial"].all() and p.found["desired"].all()
    assert p.check("reconstruction").verdict == PASS and p.check("plan").verdict == PASS


def test_a_plan_that_fails_fails_the_preview():
    """A roll of 100 degrees more: the paper's potential field stalls (docs/results.md: beyond about
    80 degrees); with the potential field alone the plan fails."""
    scenario = scenario_from_dict(_edited(_rolled(100.0)))
    p = preview_task(scenario, planner="potential-field")
    assert not p.ready
    plan = p.check("plan")
    assert plan.verdict == FAIL and plan.figure.startswith(p.task.plan.status)
    assert p.task.plan.status == "local_minimum"
    assert p.reason == f"plan: {plan.figure}"
    assert p.check("constraints").verdict == SKIP and p.check("joint path").verdict == SKIP


def test_a_pure_rotation_fails_the_reconstruction():
    def turned(data):  # the desired camera's position, turned about its optical axis
        data["poses"]["X_TC_initial"] = {**data["poses"]["X_TD"], "thetau_rad": [0.0, 0.0, 0.3]}
    p = preview_task(scenario_from_dict(_edited(turned)))
    assert not p.ready and p.check("reconstruction").verdict == FAIL
    assert "pure rotation" in p.reason or "badly conditioned" in p.reason
    assert p.check("plan").verdict == SKIP


def test_the_desired_pose_as_initial_pose_is_ready_with_nothing_to_plan():
    def same_pose(data):
        data["poses"]["X_TC_initial"] = data["poses"]["X_TD"]
    p = preview_task(scenario_from_dict(_edited(same_pose)))
    assert p.ready, p.reason
    assert p.task.plan.iterations == 0 and p.task.recon.chosen_by == "at rest"


@pytest.mark.parametrize("option, value", [("potentials", "some"), ("planner", "magic")])
def test_an_unknown_option_is_refused_before_anything_runs(paper, option, value):
    with pytest.raises(ValueError, match=f"{option} must be one of .*, got '{value}'"):
        preview_task(paper, **{option: value})


def test_command_line_on_a_safe_scenario_exits_0(tmp_path):
    out = ivs_drake("preview", "paper", "--out", tmp_path / "p")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert [line.split()[0] for line in lines[:-1]] == [PASS] * 7 + [lines[-2].split()[0]]
    assert lines[-2].split()[0] in (PASS, WARN)
    assert lines[-1].startswith("ready: a run can start")
    assert (tmp_path / "p" / "initial_image.png").read_bytes()[:8] == PNG
    assert (tmp_path / "p" / "desired_image.png").read_bytes()[:8] == PNG
    assert json.loads((tmp_path / "p" / "preview.json").read_text())["ready"] is True


def test_command_line_on_an_unreachable_scenario_exits_3_with_the_reason(tmp_path):
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(_edited(_far_base)))
    out = ivs_drake("preview", path, "--out", tmp_path / "p")
    assert out.returncode == 3, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[0].startswith("FAIL  initial pose") and lines[1].startswith("FAIL  desired pose")
    assert lines[-1].startswith("not ready: initial pose: the arm cannot reach it")
    report = json.loads((tmp_path / "p" / "preview.json").read_text())
    assert report["ready"] is False and report["reason"].startswith("initial pose")


def test_command_line_bad_input_exits_2(tmp_path):
    out = ivs_drake("preview", tmp_path / "missing.yaml")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_the_preview_draws_the_plan_over_both_images_and_the_scene_in_3d(paper, paper_preview,
                                                                         tmp_path):
    """Each image's figure holds the planned image trajectory of every mark (the plan's
    own numbers); scene.png is written; a mark the true camera cannot see gets its cause
    and a fix."""
    from ivs_drake.report.preview_figures import figure_camera_view, figure_scene

    plan = paper_preview.task.plan
    for which in ("initial", "desired"):
        ax = figure_camera_view(paper, paper_preview, which).axes[0]
        lines = [line for line in ax.lines if len(line.get_xdata()) == len(plan.s)]
        assert len(lines) == len(paper.mark_ids())
        for j, line in enumerate(lines):
            assert np.allclose(line.get_xdata(), plan.s[:, j, 0])
            assert np.allclose(line.get_ydata(), plan.s[:, j, 1])
    ax3 = figure_scene(paper, paper_preview).axes[0]
    path = [line for line in ax3.lines if line.get_label() == "planned camera path"]
    assert len(path) == 1 and len(path[0].get_data_3d()[0]) == len(plan.Y)
    paths = write_preview(paper, paper_preview, tmp_path)
    assert paths["scene"].read_bytes()[:8] == PNG


def test_a_mark_hidden_in_the_first_image_fails_with_its_cause_and_a_fix():
    """A 2 cm ball on the initial camera's line of sight to mark 1 (ground truth: the ray
    meets it): the initial image fails naming mark 1, the obstacle and what to change."""
    from ivs_drake.scenario import with_overrides

    paper = load_scenario("paper")
    X_WT = paper.X_WT()
    p_WC = (X_WT @ paper.X_TC_initial())[:3, 3]
    p_WM = X_WT[:3, :3] @ paper.p_TM()[0] + X_WT[:3, 3]
    centre = p_WC + 0.5 * (p_WM - p_WC)
    s = with_overrides(paper, **{"workcell.obstacles": [
        {"name": "ball", "shape": "sphere", "radius_m": 0.02,
         "X_WO": {"translation_m": centre.tolist(), "thetau_rad": [0, 0, 0]}}]})
    check = preview_task(s).check("initial image")
    assert check.verdict == FAIL
    assert ("mark 1 is hidden by obstacle ball in the initial image: move the initial pose "
            "or obstacle ball") in check.figure
