"""The true camera (scenario.truth) and the campaign's robustness sweeps.

Ground truth: pinhole projections written here from the scenario's geometry (not through
ivs_drake.core.camera), rotations about x built from cos / sin.
"""

import csv
import math
import subprocess
import sys

import numpy as np
import pytest

from ivs_drake.campaign import run_campaign, sweep_levels, write_outputs
from ivs_drake.campaign.columns import POSE_COLUMNS
from ivs_drake.campaign.summary import campaign_params
from ivs_drake.campaign.sweeps import SWEEPS
from ivs_drake.campaign.trials import simulate_drake
from ivs_drake.scenario import TruthConfig, load_scenario, with_overrides
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.true_camera import TrueCamera


@pytest.fixture(scope="module")
def paper():
    # eps 0.04: the same plan outcomes 3-4x faster (docs/method.md sec. 9.8)
    return with_overrides(load_scenario("paper"), **{"planner.eps": 0.04})


def _pinhole(scenario, X_TC, fx, fy, cx, cy):
    """uv (n, 2), written out: p_CM = R_TC^T (p_TM - p_TC), u = fx x / z + cx."""
    p_CM = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
    return np.column_stack([fx * p_CM[:, 0] / p_CM[:, 2] + cx,
                            fy * p_CM[:, 1] / p_CM[:, 2] + cy])


@pytest.mark.parametrize("field, value", [
    ("focal_scale", 0.0), ("focal_scale", -1.1), ("principal_point_offset_px", [1.0]),
    ("mount_offset_m", [0.0, 0.0]), ("mount_thetau_rad", [4.0, 0.0, 0.0])])
def test_bad_truth_is_refused_naming_the_field(paper, field, value):
    with pytest.raises(ValueError, match=f"truth.{field}"):
        with_overrides(paper, **{f"truth.{field}": value})
    with pytest.raises(ValueError, match=field):
        TruthConfig(**{field: value})
    with pytest.raises(ValueError, match="focal_scale"):
        TruthConfig(focal_scale=math.nan)


def test_default_truth_is_the_model_camera(paper):
    assert paper.true_intrinsics() == paper.camera.intrinsics()
    assert np.array_equal(paper.X_CC_true(), np.eye(4))
    X_TC = paper.X_TC_initial()
    assert np.allclose(TrueCamera(paper).view(X_TC).uv, paper.project_marks(X_TC), atol=1e-9)


def test_intrinsics_error_scales_and_shifts_the_true_image(paper):
    c = paper.camera
    wrong = with_overrides(paper, **{"truth.focal_scale": 1.1,
                                     "truth.principal_point_offset_px": [10.0, -10.0]})
    X_TC = paper.X_TC_initial()
    uv_true = TrueCamera(wrong).view(X_TC).uv
    uv_model = wrong.project_marks(X_TC)  # the method's model is unchanged
    assert np.allclose(uv_model, paper.project_marks(X_TC), atol=0)
    expected = _pinhole(paper, X_TC, 1.1 * c.fx_px, 1.1 * c.fy_px, c.cx_px + 10, c.cy_px - 10)
    assert np.allclose(uv_true, expected, atol=1e-9)
    centre = np.array([c.cx_px, c.cy_px])  # the expected difference from the model's image
    assert np.allclose(uv_true - uv_model, 0.1 * (uv_model - centre) + [10, -10], atol=1e-9)


def test_mount_error_moves_the_true_camera(paper):
    c, X_TC = paper.camera, paper.X_TC_initial()
    shifted = with_overrides(paper, **{"truth.mount_offset_m": [0.01, 0.0, 0.0]})
    X_true = X_TC.copy()
    X_true[:3, 3] += 0.01 * X_TC[:3, 0]  # 1 cm along the camera's x, in T
    view = TrueCamera(shifted).view(X_TC)
    assert np.linalg.norm(X_true[:3, 3] - X_TC[:3, 3]) == pytest.approx(0.01, abs=1e-15)
    assert np.allclose(view.uv, _pinhole(paper, X_true, c.fx_px, c.fy_px, c.cx_px, c.cy_px),
                       atol=1e-9)
    assert np.abs(view.uv - paper.project_marks(X_TC)).max() > 5  # ~ f 1 cm / Z
    a = math.radians(1.0)
    tilted = with_overrides(paper, **{"truth.mount_thetau_rad": [a, 0.0, 0.0]})
    R_x = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    X_true = X_TC.copy()
    X_true[:3, :3] = X_TC[:3, :3] @ R_x
    assert np.allclose(TrueCamera(tilted).view(X_TC).uv,
                       _pinhole(paper, X_true, c.fx_px, c.fy_px, c.cx_px, c.cy_px), atol=1e-9)


def test_documented_levels(paper):
    levels = sweep_levels(paper, list(SWEEPS))
    by_sweep = {kind: [lv for lv in levels if lv.sweep == kind] for kind in SWEEPS}
    assert [len(by_sweep[k]) for k in SWEEPS] == [9, 5, 3, 6]
    d_est = [lv.apply(paper).d_star_estimate_m for lv in by_sweep["dstar"]]
    assert d_est == pytest.approx([0.5 * paper.d_star_estimate_m * f for f in (1, 1.5, 2, 3, 4)])
    noisy = [lv.apply(paper) for lv in by_sweep["noise"]]
    assert [(s.noise_px, s.control.converged_error_px) for s in noisy] == \
        [(0.0, 0.5), (0.5, 1.5), (1.0, 3.0)]
    assert sweep_levels(paper, ["dstar,noise"]) == by_sweep["dstar"] + by_sweep["noise"]
    for bad in (["nope"], ["dstar", "dstar"], [""]):
        with pytest.raises(ValueError, match="sweep"):
            sweep_levels(paper, bad)


def test_tiny_sweep_campaign_rows_and_tables(paper, tmp_path):
    levels = sweep_levels(paper, ["dstar"])[1:3]  # d* x0.75 and x1
    rows = run_campaign(paper, trials=1, seed=0, controllers=["planned"], workers=1,
                        levels=levels)
    assert [(r["sweep"], r["level"]) for r in rows] == [("dstar", "d* x0.75"), ("dstar", "d* x1")]
    assert [r[k] for k in POSE_COLUMNS for r in rows[:1]] == \
        [r[k] for k in POSE_COLUMNS for r in rows[1:]]  # the same seeded pose at each level
    assert all(not r["error"] for r in rows)
    from ivs_drake.campaign import trial_scenario
    from ivs_drake.campaign.sampling import PoseRanges

    drawn, _ = trial_scenario(levels[0].apply(paper), 0, 0, PoseRanges())
    assert drawn.d_star_estimate_m == pytest.approx(0.75 * paper.d_star_estimate_m)
    direct = simulate_drake(drawn, "ideal", "planned", "both")
    assert rows[0]["final_error_px"] == pytest.approx(direct.final_error_px, abs=1e-12)
    assert rows[0]["final_error_px"] != rows[1]["final_error_px"]  # the level was applied
    params = campaign_params(paper, source="paper", trials=1, seed=0, mode="ideal",
                             controllers=["planned"], ranges=PoseRanges(), workers=1,
                             scheduler=None, levels=levels)
    paths = write_outputs(rows, params, tmp_path)
    assert paths["sweeps.png"].stat().st_size > 0
    with paths["trials.csv"].open() as stream:
        table = list(csv.DictReader(stream))
    assert [(r["sweep"], r["level"]) for r in table] == [("dstar", "d* x0.75"), ("dstar", "d* x1")]
    text = paths["summary.md"].read_text()
    assert "## Sweep: dstar" in text
    for row in rows:
        ok = int(bool(row["success"]))
        suffix = " |" if ok else f", {row['status']} x1 |"
        assert f"| {row['level']} | {ok}/1 ({100 * ok} %){suffix}" in text


def test_sweep_tables_name_the_dominant_failure():
    from ivs_drake.campaign.summary import summarize_sweeps, sweeps_markdown

    def row(level, status):
        return {"sweep": "mount", "level": level, "controller": "planned",
                "success": status == "converged", "status": status}

    rows = [row("none", "converged"), row("none", "converged"),
            row("1 deg about x", "unreachable"), row("1 deg about x", "fov_exit"),
            row("1 deg about x", "unreachable")]
    cells = summarize_sweeps(rows)["mount"]
    assert cells["none"]["planned"]["dominant_failure"] is None
    bad = cells["1 deg about x"]["planned"]
    assert bad["failures"] == {"unreachable": 2, "fov_exit": 1}
    assert bad["dominant_failure"] == "unreachable" and bad["successes"] == 0
    text = sweeps_markdown(summarize_sweeps(rows))
    assert "| none | 2/2 (100 %) |" in text
    assert "| 1 deg about x | 0/3 (0 %), unreachable x2 |" in text


def test_paper_without_error_still_converges(paper):
    run = run_ideal(paper)
    assert run.status == "converged" and run.final_error_px < 0.5


def test_cli_unknown_sweep_exits_2(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ivs_drake", "campaign", "--sweep", "dstar,nope",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=60,
                         check=False)
    assert out.returncode == 2 and "nope" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_rendered_camera_is_the_true_camera():
    """With intrinsics and mount errors, the rendered image is the TRUE camera's."""
    from ivs_drake.drake.run import run_drake
    from ivs_drake.servo.true_camera import TrueCamera

    base = load_scenario("paper")
    scenario = with_overrides(base, **{"truth.focal_scale": 1.05,
                                       "truth.mount_offset_m": [0.005, 0.0, 0.0]})
    run = run_drake(scenario, mode="rendered", potentials="none")
    first = run.log["s"][0]
    true_first = TrueCamera(scenario).view(scenario.X_TC_initial()).uv
    model_first = scenario.initial_image()
    assert np.abs(first - true_first).max() < 0.5
    assert np.abs(first - model_first).max() > 5.0  # the errors are really there
    np.testing.assert_allclose(run.s_goal, TrueCamera(scenario).view(scenario.X_TD()).uv,
                               atol=0.5)  # s* taught by the true camera


def _whole_in_image(scenario, X_TC, focal_scale):
    """(n,) bool, written out: each mark's centre at least its image radius f r / Z plus
    1.5 px (core.camera.BORDER_TOUCH_PX) inside the image of the camera of focal lengths
    focal_scale times the model's (principal point exact, no mount error)."""
    c = scenario.camera
    f = focal_scale * c.fx_px
    uv = _pinhole(scenario, X_TC, f, focal_scale * c.fy_px, c.cx_px, c.cy_px)
    depth = ((scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3])[:, 2]
    margin = np.minimum(np.minimum(uv[:, 0], c.width_px - uv[:, 0]),
                        np.minimum(uv[:, 1], c.height_px - uv[:, 1]))
    return margin >= f * scenario.target.mark_radius_m / depth + 1.5


def _no_run(scenario, mode, controller, potentials):
    raise RuntimeError("not run")  # the row keeps its drawn pose


def test_sampler_refuses_a_first_image_the_true_camera_cuts(paper):
    """Judged with the true camera of focal x1.1, a candidate the model camera sees whole
    but the x1.1 camera cuts (ground truth written out) is redrawn."""
    from ivs_drake.campaign import sampling

    trial_scenario, long_focal = sampling.trial_scenario, TruthConfig(focal_scale=1.1)
    ranges, seed = sampling.PoseRanges(), 21
    found = 0
    for trial in range(12):
        model, pose = trial_scenario(paper, seed, trial, ranges)
        if pose.redraws or _whole_in_image(paper, model.X_TC_initial(), 1.1).all():
            continue  # wanted: a first candidate the model accepts and x1.1 cuts
        found += 1
        assert _whole_in_image(paper, model.X_TC_initial(), 1.0).all()
        judged, judged_pose = trial_scenario(paper, seed, trial, ranges, (long_focal,))
        assert judged_pose.redraws >= 1
        assert _whole_in_image(paper, judged.X_TC_initial(), 1.1).all()
        # the accepted pose is a later candidate of the same seeded stream
        rng = sampling.trial_rng(seed, trial)
        p0, aim = paper.X_TC_initial()[:3, 3], paper.p_TM().mean(axis=0)
        candidates = [sampling.draw_candidate(rng, p0, aim, ranges)[0]
                      for _ in range(judged_pose.redraws + 1)]
        np.testing.assert_allclose(candidates[-1], judged.X_TC_initial(), atol=1e-9)
        np.testing.assert_allclose(candidates[0], model.X_TC_initial(), atol=1e-9)
    assert found >= 1  # seed 21 has such trials (5 of its first 20)
    with pytest.raises(ValueError, match="truths"):
        trial_scenario(paper, seed, 0, ranges, ())


def test_every_level_of_a_sweep_replays_the_same_poses_valid_at_every_level(paper):
    """The poses of a sweep are drawn valid for the true camera of each of its levels
    (sweeps.judging_truths) and are the same at every level; the dstar sweep, which moves
    no true camera, replays the poses of a campaign without a sweep."""
    levels = sweep_levels(paper, ["intrinsics", "dstar"])
    rows = run_campaign(paper, trials=8, seed=21, controllers=["planned"], workers=1,
                        simulate=_no_run, levels=levels)
    plain = run_campaign(paper, trials=8, seed=21, controllers=["planned"], workers=1,
                         simulate=_no_run)
    poses = {}
    for row in rows:
        poses.setdefault((row["sweep"], row["trial"]), set()).add(
            tuple(row[k] for k in POSE_COLUMNS))
    assert all(len(pose) == 1 for pose in poses.values())
    for row in plain:
        assert poses["dstar", row["trial"]] == {tuple(row[k] for k in POSE_COLUMNS)}
    from ivs_drake.campaign.sampling import with_pose

    moved = 0
    for trial in range(8):
        (pose,) = poses["intrinsics", trial]
        X_TC = with_pose(paper, _X_TC_from_columns(pose)).X_TC_initial()
        for scale in (0.9, 0.95, 1.0, 1.05, 1.1):
            assert _whole_in_image(paper, X_TC, scale).all(), (trial, scale)
        for level in levels[5:9]:  # the principal point offsets: the true camera's view
            view = TrueCamera(level.apply(with_pose(paper, X_TC))).view(X_TC)
            assert (view.margin_px >= view.radius_px + 1.5).all(), (trial, level.label)
        moved += poses["intrinsics", trial] != poses["dstar", trial]
    assert moved >= 1  # some nominal poses are cut at some level and were redrawn


def _X_TC_from_columns(pose) -> np.ndarray:
    """X_TC (4, 4) from the POSE_COLUMNS values (p_TC, theta*u of R_TC)."""
    from ivs_drake.core.rotation import rotation_from_thetau

    X = np.eye(4)
    X[:3, :3], X[:3, 3] = rotation_from_thetau(np.array(pose[3:])), pose[:3]
    return X


@pytest.mark.parametrize("trial", [0, 3])
def test_a_long_focal_length_keeps_the_true_image_on_the_planned_one(paper, trial):
    """The plan is made from the TRUE camera's images (s_initial, the taught s*) and the
    servo tracks it in the true image, so a focal length 10 % off does not magnify the
    planned margins away: along an ideal run (the arm out of the question) of a large-roll
    sweep trial at focal x1.1, the true image stays within the tracking error of the planned
    one, and that error within the plan's 10 px border margin (not the focal error times a
    mark's distance to the principal point, 20-40 px here): every mark stays inside the
    true image (ground truth)."""
    from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
    from ivs_drake.campaign.sweeps import judging_truths

    truths = judging_truths(paper, sweep_levels(paper, ["intrinsics"]))[0]
    scenario, pose = trial_scenario(with_overrides(paper, **{"truth.focal_scale": 1.1}), 21,
                                    trial, PoseRanges(), truths)
    assert abs(pose.roll_deg) > 90
    true_first = TrueCamera(scenario).view(scenario.X_TC_initial()).uv
    run = run_ideal(scenario, "planned")
    assert run.status == "converged", run.message
    np.testing.assert_allclose(run.task.plan.s[0], true_first, atol=1.0)  # reprojection
    # a mark's true margin differs from its planned one by at most its tracking error
    tracking = np.linalg.norm(run.log["s"] - run.log["s_star"], axis=2)
    assert np.isfinite(tracking).all()  # every mark found in every frame
    assert tracking.max() < scenario.planner.constraints.border_margin_px
    assert run.log["border_margin_px"].min() > 0
