"""Honest records, each provoked for real and compared with
ground truth the code under test did not produce: pinhole projections and poses computed
here from the scenario, the rendered extractor's blobs, a subprocess's terminal line."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from pydrake.common.value import AbstractValue
from pydrake.systems.sensors import ImageRgba8U

from ivs_drake.campaign.columns import COLUMNS
from ivs_drake.campaign.rows import row_figures
from ivs_drake.campaign.summary import summarize, summary_markdown
from ivs_drake.core.pose import look_at
from ivs_drake.drake.run import run_drake
from ivs_drake.drake.systems.feature_extractor import FeatureExtractor
from ivs_drake.drake.task_setup import true_camera_image
from ivs_drake.report.metrics import run_metrics
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.true_camera import TrueCamera

#: P1 hides mark 7 from this initial pose (tests/end_to_end/test_statuses.py).
HIDDEN_7_POSE = {"poses.X_TC_initial.translation_m": [-0.70564, -0.06436, -0.6],
                 "poses.X_TC_initial.thetau_rad": [-0.06856, 0.83828, 0.03056]}


def _pinhole(scenario, R_TC, p_TC):
    """The marks' pixel projections (n, 2) at the camera pose (R_TC, p_TC), from scratch."""
    p_CM = (scenario.p_TM() - p_TC) @ R_TC
    cam = scenario.camera
    return p_CM[:, :2] / p_CM[:, 2:] * [cam.fx_px, cam.fy_px] + [cam.cx_px, cam.cy_px]


def _angle_deg(R_a, R_b) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1) / 2, -1, 1))))


def _metrics(run, scenario, controller="planned", mode="ideal"):
    return run_metrics(run, scenario, mode=mode, potentials=None, controller=controller)


# --- item 2: pixel noise in rendered mode ---

@pytest.fixture(scope="module")
def noisy_rendered(paper):
    """A short rendered run with 1 px of noise: classic IBVS from 1 cm beside the desired
    pose, which cannot hold the 0.5 px threshold under that noise: it times out after 0.6 s
    (16 frames). Run twice with the same seed."""
    p = paper.X_TD()[:3, 3] + [0.01, 0.0, 0.0]
    scenario = with_overrides(paper, noise_px=1.0, noise_seed=3, **{
        "poses.X_TC_initial.translation_m": p.tolist(),
        "poses.X_TC_initial.thetau_rad": [0.0, 0.0, 0.0],
        "control.timeout_s": 0.6, "control.converged_hold_s": 0.1})
    return scenario, [run_drake(scenario, mode="rendered", controller="ibvs-desired")
                      for _ in range(2)]


@pytest.mark.slow
def test_rendered_features_carry_the_scenario_noise(noisy_rendered):
    scenario, (run, _) = noisy_rendered
    assert run.status == "timeout", run.message
    log = run.log
    truth = np.array([_pinhole(scenario, R, p) for R, p in zip(log["R_TC"], log["p_TC"])])
    residual = (log["s"] - truth).ravel()
    assert residual.size >= 300 and np.all(np.isfinite(residual))
    assert abs(residual.mean()) < 0.15
    assert 0.85 < residual.std() < 1.15  # noise_px = 1 (measured 1.00; noiseless: 0.10 px)
    # The taught s*: the rendered desired image with its own noise draw.
    taught = run.s_goal - _pinhole(scenario, scenario.X_TD()[:3, :3], scenario.X_TD()[:3, 3])
    assert 0.5 < taught.std() < 1.6
    assert not np.allclose(taught, residual[:taught.size].reshape(taught.shape))


@pytest.mark.slow
def test_rendered_noise_is_reproducible_for_a_seed(noisy_rendered):
    _, (first, second) = noisy_rendered
    np.testing.assert_array_equal(first.log["s"], second.log["s"])
    np.testing.assert_array_equal(first.s_goal, second.s_goal)


def _disks_image(uv, size=(160, 120), radius_px=5.0) -> ImageRgba8U:
    import cv2

    width, height = size
    gray = np.full((height, width), 20, np.uint8)
    for u, v in uv:
        cv2.circle(gray, (round(u * 16 - 8), round(v * 16 - 8)), round(radius_px * 16), 250,
                   -1, cv2.LINE_AA, 4)
    image = ImageRgba8U(width, height)
    image.mutable_data[:, :, :3] = gray[:, :, None]
    image.mutable_data[:, :, 3] = 255
    return image


@pytest.mark.parametrize("frame", [0, 7])
def test_extractor_noise_is_seeded_per_frame(frame):
    centres = np.array([[30.2, 40.6], [90.5, 70.3], [130.7, 30.1]])

    def features(noise_px, noise_seed):
        system = FeatureExtractor(centres, period_s=0.04, noise_px=noise_px,
                                  noise_seed=noise_seed)
        context = system.CreateDefaultContext()
        context.SetTime(0.04 * frame)
        system.color_image_input_port().FixValue(context, AbstractValue.Make(
            _disks_image(centres)))
        return system.features_output_port().Eval(context).reshape(-1, 2)

    clean = features(0.0, 0)
    np.testing.assert_allclose(clean, centres, atol=0.1)
    np.testing.assert_array_equal(features(2.0, 5), features(2.0, 5))
    assert not np.allclose(features(2.0, 5), features(2.0, 6))
    assert 0.3 < np.std(features(2.0, 5) - clean) < 5.0
    with pytest.raises(ValueError, match="noise_seed"):
        FeatureExtractor(centres, period_s=0.04, noise_px=1.0, noise_seed=-1)


# --- item 3: the final camera pose error ---

def test_pose_errors_against_the_true_desired_pose(paper):
    # A run stopped at its first frame (mark 7 hidden): the camera is at the initial pose.
    scenario = with_overrides(paper, **HIDDEN_7_POSE)
    run = run_drake(scenario, mode="ideal")
    assert run.status == "occluded" and len(run.log["t_s"]) == 1
    metrics = _metrics(run, scenario)["run"]
    X_TC, X_TD = scenario.X_TC_initial(), scenario.X_TD()
    assert metrics["final_translation_error_m"] == pytest.approx(
        np.linalg.norm(X_TC[:3, 3] - X_TD[:3, 3]), abs=1e-5)  # the arm's IK tolerance
    assert metrics["final_rotation_error_deg"] == pytest.approx(
        _angle_deg(X_TD[:3, :3], X_TC[:3, :3]), abs=1e-3)
    assert metrics["final_rotation_error_deg"] > 30  # a pose far off, visible in the record
    # A converged run ends at the desired pose.
    fig7 = _metrics(run_ideal(paper), paper, mode="ideal-loop")["run"]
    assert fig7["status"] == "converged"
    assert fig7["final_translation_error_m"] < 1e-3 and fig7["final_rotation_error_deg"] < 0.1
    # Campaign rows and summaries carry both.
    rows = []
    loop = _metrics(run_ideal(paper), paper, mode="ideal-loop")
    for metrics_run, controller in ((_metrics(run, scenario), "planned"), (loop, "planned")):
        row = dict.fromkeys(COLUMNS)
        row.update(trial=len(rows), controller=controller, redraws=0, error=None,
                   **row_figures(metrics_run))
        rows.append(row)
    assert rows[0]["final_translation_error_m"] == metrics["final_translation_error_m"]
    stats = summarize(rows)["planned"]
    assert stats["worst_final_rotation_error_deg"] == metrics["final_rotation_error_deg"]
    assert stats["median_final_translation_error_m"] == pytest.approx(
        np.median([r["final_translation_error_m"] for r in rows]))
    text = summary_markdown(summarize(rows), {}, rows)
    assert "final position error (mm)" in text and "final rotation error (deg)" in text
    assert f"{1e3 * metrics['final_translation_error_m']:.3g}" in text


# --- item 7: the ideal camera loses what the extractor cannot keep ---

def test_ideal_camera_and_extractor_agree_on_small_disks(paper):
    """Seen from 0.5 m, P1's disks cover 145-209 px at 30 deg from its normal and 74-140 px
    at 60 deg; with vision.min_area_px 125 the extractor keeps them all at 30 deg and only
    mark 2 at 60 deg. The ideal camera (pi r^2 cos(angle) below min_area_px) finds the
    same; before, it counted every mark in front, inside the image and unhidden."""
    scenario = with_overrides(paper, **{"vision.min_area_px": 125.0})
    X_WT = scenario.robot.X_WT.X()
    normal, p_TM = scenario.target.parts[0].normal(), scenario.p_TM()
    centre = p_TM[:4].mean(axis=0)
    side = np.cross(normal, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    camera = TrueCamera(scenario)
    for angle_deg, kept in ((30, [1, 2, 3, 4]), (60, [2])):
        a = np.radians(angle_deg)
        X_TC = look_at(centre + 0.5 * (np.cos(a) * normal + np.sin(a) * side), centre,
                       up_A=normal)
        view = camera.view(X_TC)
        _, _, rendered = true_camera_image(scenario, X_WT, view.uv, X_WC=X_WT @ X_TC)
        assert (np.flatnonzero(rendered[:4]) + 1).tolist() == kept  # ground truth
        assert (np.flatnonzero(view.found[:4]) + 1).tolist() == kept
        assert not view.hidden[:4].any() and np.all(view.margin_px[:4] > 50)


# --- item 8: one definition of the final and tracking errors ---

def test_errors_skip_missing_marks_with_one_definition(paper):
    small = with_overrides(paper, **{"vision.min_area_px": 40.0})  # mark 5 is lost
    run = run_drake(small, mode="ideal", controller="ibvs-current")
    assert run.status == "feature_lost" and np.isnan(run.log["s"][-1, 4]).all()
    truth = _pinhole(small, run.log["R_TC"][-1], run.log["p_TC"][-1])
    found = np.arange(11) != 4
    expected = np.sqrt(np.mean(np.sum((truth[found] - run.s_goal[found]) ** 2, axis=1)))
    assert run.final_error_px == pytest.approx(expected, rel=1e-9)
    assert run.final_marks_found == 10
    metrics = _metrics(run, small, "ibvs-current")["run"]
    assert metrics["final_error_px"] == run.final_error_px
    assert metrics["final_marks_found"] == 10
    # Classic IBVS tracks no trajectory: no tracking error, in the result or in metrics.
    assert np.isnan(run.max_tracking_error_px) and metrics["max_tracking_error_px"] is None


def test_tracking_error_of_the_planned_law(paper):
    run = run_ideal(paper)
    metrics = _metrics(run, paper)["run"]
    s_ref = np.array([run.task.trajectory.s_star(t) for t in run.log["t_s"]])
    truth = np.array([_pinhole(paper, R, p) for R, p in zip(run.log["R_TC"], run.log["p_TC"])])
    expected = np.linalg.norm(truth - s_ref, axis=2).max()
    assert run.max_tracking_error_px == pytest.approx(expected, rel=1e-9)
    assert metrics["max_tracking_error_px"] == run.max_tracking_error_px < 5.0


# --- item 9: a failed run names why on the terminal ---

def _run_cli(*args):
    return subprocess.run([sys.executable, "-m", "ivs_drake", "run", *map(str, args)],
                          capture_output=True, text=True, timeout=600, check=False)


def test_failed_runs_name_why_on_the_terminal(paper, tmp_path):
    data = with_overrides(paper, **HIDDEN_7_POSE).to_dict()
    data["name"] = "hidden7"
    path = tmp_path / "hidden7.yaml"
    path.write_text(yaml.safe_dump(data))
    out = _run_cli(path, "--mode", "ideal", "--out", tmp_path / "hidden7")
    assert out.returncode == 3, out.stderr
    line = out.stdout.strip().splitlines()[-1]
    assert line.startswith("occluded: t = 0.00 s (frame 0): marks [7] hidden (7: by P1)"), line
    assert "frames 1" in line
    metrics = json.loads((tmp_path / "hidden7" / "metrics.json").read_text())
    assert metrics["run"]["message"] in line
    # Classic IBVS with L at s* leaves the image at once: the line names the mark, the
    # border and the frame, and shows no tracking error (the law tracks no trajectory).
    out = _run_cli("paper", "--mode", "ideal", "--controller", "ibvs-desired",
                   "--out", tmp_path / "ibvs")
    assert out.returncode == 3, out.stderr
    line = out.stdout.strip().splitlines()[-1]
    assert line.startswith("fov_exit: t = ") and "left the image" in line, line
    assert "border" in line and "(frame " in line and "max tracking error" not in line
