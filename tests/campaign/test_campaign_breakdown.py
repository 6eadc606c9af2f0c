"""How a campaign reports its sampling: Wilson intervals, redraw reasons, difficulty bins,
the stratified roll, the stages of the plans, the glossary, and resuming older folders.

Ground truth: Wilson intervals by scipy and by hand, rows written by hand, the loader's
refusals recomputed from the scenario's geometry (pinhole written out), rotation angles
by scipy's Rotation.
"""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import binomtest, kstest

from ivs_drake.campaign import COLUMNS, PoseRanges, campaign_params, run_campaign
from ivs_drake.campaign.breakdown import plan_stages, redraw_figures, roll_counts, success_by_bin
from ivs_drake.campaign.intervals import rate_text, wilson_interval
from ivs_drake.campaign.sampling import (
    REDRAW_REASONS,
    draw_candidate,
    reasons_of,
    roll_bins,
    trial_rng,
    trial_roll_bin,
    trial_scenario,
)
from ivs_drake.campaign.store import CampaignFolder
from ivs_drake.scenario import load_scenario, with_overrides

Z = 1.959963984540054


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper")


# --- the Wilson score interval ----------------------------------------------------------

@pytest.mark.parametrize("k, n, hand", [
    (0, 10, (0.0, (Z * Z / 10) / (1 + Z * Z / 10))),  # hi = z^2/n / (1 + z^2/n) = 0.2775
    (10, 10, (1 / (1 + Z * Z / 10), 1.0)),  # lo = 1 / (1 + z^2/n) = 0.7225
    (5, 10, (0.236593, 0.763407)),  # 0.5 -+ 1.41601 * sqrt(0.025 + 0.0096037)
])
def test_wilson_interval_against_hand_computed_values(k, n, hand):
    assert wilson_interval(k, n) == pytest.approx(hand, abs=1e-6)


@pytest.mark.parametrize("k, n", [(0, 10), (10, 10), (5, 10), (1, 3), (37, 100), (1, 1),
                                  (99, 1000)])
def test_wilson_interval_against_scipy(k, n):
    reference = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((reference.low, reference.high), abs=1e-9)


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0), (1.0, 2), (True, 2)])
def test_wilson_interval_refuses_bad_counts(k, n):
    with pytest.raises(ValueError, match="successes <= trials"):
        wilson_interval(k, n)


def test_rate_text_gives_count_rate_and_interval():
    assert rate_text(7, 10) == "7/10 (70 %, 40-89 %)"
    assert rate_text(0, 0) == "0/0"


# --- binning rows written by hand ----------------------------------------------------------

def _row(trial, controller, roll, rotation, success, **extra):
    return {"trial": trial, "controller": controller, "roll_deg": roll,
            "initial_rotation_deg": rotation, "success": success, **extra}


HAND_ROWS = [
    # trial, controller, roll_deg, initial_rotation_deg, success
    _row(0, "planned", -10.0, 20.0, True, redraws=2, redraw_reasons="outside_image:2"),
    _row(0, "pbvs", -10.0, 20.0, False, redraws=2, redraw_reasons="outside_image:2"),
    _row(1, "planned", 45.0, 44.99, True, redraws=0, redraw_reasons=None),
    _row(1, "pbvs", 45.0, 44.99, True, redraws=0, redraw_reasons=None),
    _row(2, "planned", -134.9, 100.0, False, redraws=3,
         redraw_reasons="outside_image:1;cut_by_border:2"),
    _row(2, "pbvs", -134.9, 100.0, True, redraws=3,
         redraw_reasons="outside_image:1;cut_by_border:2"),
    _row(3, "planned", 180.0, 179.0, True, redraws=1, redraw_reasons="hidden:1"),
    _row(3, "pbvs", 180.0, 179.0, False, redraws=1, redraw_reasons="hidden:1"),
    _row(4, "planned", None, None, False, redraws=4, redraw_reasons="back_of_plate:4"),
    _row(4, "pbvs", None, None, False, redraws=4, redraw_reasons="back_of_plate:4"),
]


def test_success_by_roll_and_rotation_bins_of_hand_written_rows():
    # |roll|: 10 -> 0-45, 45 -> 45-90, 134.9 -> 90-135, 180 -> 135-180; trial 4 no pose
    assert success_by_bin(HAND_ROWS, "roll_deg") == {
        "planned": [[1, 1], [1, 1], [0, 1], [1, 1]], "pbvs": [[0, 1], [1, 1], [1, 1], [0, 1]]}
    # rotation: 20 and 44.99 -> 0-45, 100 -> 90-135, 179 -> 135-180
    assert success_by_bin(HAND_ROWS, "initial_rotation_deg") == {
        "planned": [[2, 2], [0, 0], [0, 1], [1, 1]], "pbvs": [[1, 2], [0, 0], [1, 1], [0, 1]]}


def test_sampled_roll_counts_count_trials_once_against_the_uniform_share():
    counts = roll_counts(HAND_ROWS, 170.0)
    assert counts["sampled"] == [1, 1, 1, 1]  # 4 trials with a pose, 2 rows each
    assert counts["expected"] == pytest.approx([4 * 45 / 170] * 3 + [4 * 35 / 170])
    assert roll_counts(HAND_ROWS, 90.0)["expected"] == pytest.approx([2, 2, 0, 0])


def test_redraws_are_counted_once_per_trial_by_reason():
    figures = redraw_figures(HAND_ROWS)
    assert figures == {"trials": 5, "drawn": 4, "redraws": 10, "by_reason": {
        "outside_image": 3, "back_of_plate": 4, "hidden": 1, "cut_by_border": 2}}
    assert list(figures["by_reason"]) == [k for k in REDRAW_REASONS if k in figures["by_reason"]]


def test_plan_stages_of_hand_written_rows():
    rows = [{"controller": "planned", "plan_stage": stage, "global_stage_ran": ran,
             "stage_one_status": status} for stage, ran, status in (
        ("potential_field", False, None), ("potential_field", False, None),
        ("global", True, "local_minimum"), ("global", True, "occluded"),
        ("global", True, "local_minimum"), ("potential_field", True, None), (None, None, None))]
    rows.append({"controller": "pbvs", "plan_stage": None})
    assert plan_stages(rows) == {"plans": 6, "stage_one_alone": 2, "global_path": 3,
                                 "stage_one_kept": 1,
                                 "stage_one_statuses": {"local_minimum": 2, "occluded": 1},
                                 "chosen_by": {"-": 6}}


# --- the stratified roll ---------------------------------------------------------------

def test_roll_bins_cover_the_range():
    assert roll_bins(170.0) == [(0, 45), (45, 90), (90, 135), (135, 170)]
    assert roll_bins(90.0) == [(0, 45), (45, 90)]
    assert roll_bins(100.0) == [(0, 45), (45, 90), (90, 100)]
    assert roll_bins(0.0) == [(0.0, 0.0)]


def test_stratified_trials_draw_their_roll_in_their_bin_evenly(paper):
    ranges = PoseRanges(stratify_roll=True)
    bins = roll_bins(ranges.roll_deg)
    per_bin = [0] * len(bins)
    rolls = []
    for trial in range(10):
        lo, hi = trial_roll_bin(trial, ranges)
        _, pose = trial_scenario(paper, 5, trial, ranges)
        assert lo <= abs(pose.roll_deg) <= hi
        per_bin[bins.index((lo, hi))] += 1
        rolls.append(pose.roll_deg)
    assert max(per_bin) - min(per_bin) <= 1 and sum(per_bin) == 10
    assert per_bin == [3, 3, 2, 2]
    again = [trial_scenario(paper, 5, trial, ranges)[1].roll_deg for trial in (7, 3)]
    assert again == [rolls[7], rolls[3]]  # seeded per trial, whatever the order
    assert trial_roll_bin(3, PoseRanges()) is None


def test_a_bin_roll_is_uniform_in_the_bin_with_either_sign(paper):
    rng, ranges = np.random.default_rng(11), PoseRanges()
    p0, aim = paper.X_TC_initial()[:3, 3], paper.p_TM().mean(axis=0)
    rolls = np.array([draw_candidate(rng, p0, aim, ranges, (45.0, 90.0))[3]
                      for _ in range(1000)])
    assert np.all((45 <= np.abs(rolls)) & (np.abs(rolls) <= 90))
    assert kstest((np.abs(rolls) - 45) / 45, "uniform").pvalue > 1e-3
    assert 0.44 < np.mean(rolls > 0) < 0.56


def test_without_stratification_the_candidates_are_the_uniform_draws(paper):
    ranges = PoseRanges()
    p0, aim = paper.X_TC_initial()[:3, 3], paper.p_TM().mean(axis=0)
    for trial in range(4):
        _, pose = trial_scenario(paper, 0, trial, ranges)
        rng = trial_rng(0, trial)
        candidates = [draw_candidate(rng, p0, aim, ranges) for _ in range(pose.redraws + 1)]
        np.testing.assert_allclose(candidates[-1][0], pose.X_TC, atol=1e-9)


# --- redraw reasons against the geometry -----------------------------------------------

def _loader_kind(scenario, X_TC) -> str | None:
    """The loader's refusal of X_TC, written out from the geometry (its order: behind the
    camera, outside the image, back of a plate), None when it accepts it."""
    c = scenario.camera
    p_CM = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
    if np.any(p_CM[:, 2] <= 0):
        return "behind_camera"
    u = c.fx_px * p_CM[:, 0] / p_CM[:, 2] + c.cx_px
    v = c.fy_px * p_CM[:, 1] / p_CM[:, 2] + c.cy_px
    if np.any((u < 0) | (u > c.width_px) | (v < 0) | (v > c.height_px)):
        return "outside_image"
    for part in scenario.target.parts:
        if part.normal() @ (X_TC[:3, 3] - part.plate_vertices().mean(axis=0)) <= 0:
            return "back_of_plate"
    return None


def _whole(scenario, X_TC) -> bool:
    """Every mark's disk inside the model camera's image (margin >= f r / Z + 1.5 px)."""
    c = scenario.camera
    p_CM = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
    u = c.fx_px * p_CM[:, 0] / p_CM[:, 2] + c.cx_px
    v = c.fy_px * p_CM[:, 1] / p_CM[:, 2] + c.cy_px
    margin = np.minimum(np.minimum(u, c.width_px - u), np.minimum(v, c.height_px - v))
    return bool(np.all(margin >= c.fx_px * scenario.target.mark_radius_m / p_CM[:, 2] + 1.5))


def test_every_refusal_is_recorded_with_its_kind(paper):
    ranges = PoseRanges(tilt_deg=12.0)  # many candidates leave the image
    p0, aim = paper.X_TC_initial()[:3, 3], paper.p_TM().mean(axis=0)
    seen = set()
    for trial in range(6):
        _, pose = trial_scenario(paper, 5, trial, ranges)
        assert len(pose.refusals) == pose.redraws
        rng = trial_rng(5, trial)
        for kind in pose.refusals:
            X_TC = draw_candidate(rng, p0, aim, ranges)[0]
            expected = _loader_kind(paper, X_TC)
            if expected is None:  # the loader accepted it: the true camera refused it
                assert kind in ("hidden", "cut_by_border")
                if _whole(paper, X_TC):
                    assert kind == "hidden"
            else:
                assert kind == expected
            seen.add(kind)
        assert _loader_kind(paper, draw_candidate(rng, p0, aim, ranges)[0]) is None
    assert {"outside_image", "cut_by_border"} <= seen


def _no_run(scenario, mode, controller, potentials):
    raise RuntimeError("not run")


def test_a_trial_without_a_valid_pose_records_its_refusals(paper):
    hopeless = PoseRanges(radius_m=0.0, tilt_deg=80.0, max_attempts=2)
    rows = run_campaign(paper, trials=6, seed=0, controllers=["pbvs"], ranges=hopeless,
                        workers=1, simulate=_no_run)
    failed = [row for row in rows if "no valid initial pose in 2 attempts" in row["error"]]
    assert failed and len(failed) < len(rows)
    for row in failed:
        assert row["status"] == "error" and row["roll_deg"] is None
        assert row["redraws"] == 2 and sum(reasons_of(row["redraw_reasons"]).values()) == 2
    assert redraw_figures(rows)["redraws"] == sum(row["redraws"] for row in rows)


# --- a small real campaign: summary.md against its rows ---------------------------------

def _cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "ivs_drake", "campaign", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, check=False)


@pytest.fixture(scope="module")
def small_campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign") / "c"
    result = _cli("paper", "--mode", "ideal", "--trials", 3, "--seed", 0, "--controllers",
                  "planned", "ibvs-current", "--workers", 1, "--out", out)
    assert result.returncode == 0, result.stderr
    with (out / "trials.csv").open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    return out, rows, (out / "summary.md").read_text()


def _wilson_percent(k, n):
    ci = binomtest(k, n).proportion_ci(method="wilson")
    return f"{100 * ci.low:.0f}-{100 * ci.high:.0f} %"


def test_summary_figures_match_the_rows(paper, small_campaign):
    _, rows, text = small_campaign
    assert [row["controller"] for row in rows] == ["planned", "ibvs-current"] * 3
    for controller in ("planned", "ibvs-current"):
        ok = sum(row["success"] == "True" for row in rows if row["controller"] == controller)
        assert (f"| {controller} | 3 | {ok} ({100 * ok / 3:.0f} %) | {_wilson_percent(ok, 3)} |"
                in text)
    trials = rows[::2]
    redraws = sum(int(row["redraws"]) for row in trials)
    assert f"after {redraws} refused candidates" in text
    by_reason = {}
    for row in trials:
        for item in filter(None, row["redraw_reasons"].split(";")):
            kind, count = item.split(":")
            by_reason[kind] = by_reason.get(kind, 0) + int(count)
    assert sum(by_reason.values()) == redraws
    for kind, count in by_reason.items():
        assert f"(`{kind}`) | {count} |" in text
    # |roll| per bin, and the rotation angle of each row recomputed from its pose
    R_TD = Rotation.from_matrix(paper.X_TD()[:3, :3])
    sampled = [0] * 4
    for row in rows:
        R_TC = Rotation.from_rotvec([float(row[f"thetau_TC_{a}_rad"]) for a in "xyz"])
        angle = math.degrees((R_TD.inv() * R_TC).magnitude())
        assert float(row["initial_rotation_deg"]) == pytest.approx(angle, abs=1e-6)
    for row in trials:
        sampled[min(int(abs(float(row["roll_deg"])) // 45), 3)] += 1
    assert "| trials sampled | " + " | ".join(map(str, sampled)) + " |" in text
    assert "| expected, roll uniform in +-170.0 deg | 0.8 | 0.8 | 0.8 | 0.6 |" in text
    for controller in ("planned", "ibvs-current"):
        cells = []
        for lo in (0, 45, 90, 135):
            mine = [row for row in rows if row["controller"] == controller
                    and lo <= abs(float(row["roll_deg"])) < lo + 45]
            k = sum(row["success"] == "True" for row in mine)
            cells.append(f"{k}/{len(mine)}" + (f" ({100 * k / len(mine):.0f} %, "
                                               f"{_wilson_percent(k, len(mine))})"
                                               if mine else ""))
        assert f"| {controller} | " + " | ".join(cells) + " |" in text
    planned = [row for row in rows if row["controller"] == "planned"]
    alone = sum(row["plan_stage"] == "potential_field" and row["global_stage_ran"] == "False"
                for row in planned)
    assert f"made {alone} of 3 plans" in text and _wilson_percent(alone, 3) in text
    assert all(row["plan_stage"] in ("potential_field", "global") for row in planned)
    assert all(row["plan_stage"] == "" for row in rows if row["controller"] != "planned")


def test_summary_defines_every_column_and_figure(small_campaign):
    out, _, text = small_campaign
    glossary = text[text.index("## Glossary"):]
    for column in COLUMNS:
        assert f"- `{column}`: " in glossary
    assert "- `path_ratio`: camera path length" in glossary
    for figure in ("95 % Wilson interval", "median path ratio", "stage one alone",
                   "success by difficulty", "trials sampled / expected"):
        assert f"- **{figure}**: " in glossary
    record = json.loads((out / "campaign.json").read_text())
    assert record["ranges"]["stratify_roll"] is False
    assert record["breakdown"]["redraws"]["trials"] == 3


def test_cli_stratify_roll_is_recorded_and_stratifies(tmp_path):
    out = tmp_path / "s"
    result = _cli("paper", "--trials", 2, "--controllers", "ibvs-current", "--workers", 1,
                  "--roll-deg", 90, "--stratify-roll", "--out", out)
    assert result.returncode == 0, result.stderr
    assert json.loads((out / "campaign.json").read_text())["ranges"]["stratify_roll"] is True
    with (out / "trials.csv").open(newline="") as stream:
        rolls = [abs(float(row["roll_deg"])) for row in csv.DictReader(stream)]
    assert rolls[0] < 45 <= rolls[1] <= 90
    assert "|roll| stratified over 45 deg bins" in (out / "summary.md").read_text()


# --- resuming a folder of an earlier version ------------------------------------------------

def _old_folder(tmp_path, paper, with_row: bool):
    """A folder as an earlier version wrote it: campaign.json without ranges.stratify_roll,
    trials.csv without the later columns."""
    params = campaign_params(paper, source="paper", trials=2, seed=0, mode="ideal",
                             controllers=["pbvs"], ranges=PoseRanges(), workers=1,
                             scheduler=None)
    old = json.loads(json.dumps(params))
    del old["ranges"]["stratify_roll"]
    (tmp_path / "campaign.json").write_text(json.dumps({**old, "complete": False}))
    header = ("trial,controller,sweep,level,seed,noise_seed,mode,potentials,p_TC_x_m,"
              "p_TC_y_m,p_TC_z_m,thetau_TC_x_rad,thetau_TC_y_rad,thetau_TC_z_rad,offset_m,"
              "tilt_deg,roll_deg,redraws,status,success,plan_status,final_error_px,"
              "max_tracking_error_px,final_translation_error_m,final_rotation_error_deg,"
              "path_ratio,frames,frames_all_marks_visible,hidden_frames,fov_margin_px,"
              "min_joint_limit_margin_rad,wall_time_s,message,error\n")
    row = "0,pbvs,,,0,1,ideal,,0,0,0,0,0,0,0,0,0,0,error,False,,,,,,,,,,,,0.1,,E: x\n"
    (tmp_path / "trials.csv").write_text(header + (row if with_row else ""))
    return params


def test_an_earlier_versions_folder_is_refused_in_one_line_or_resumed_when_empty(tmp_path,
                                                                                   paper):
    params = _old_folder(tmp_path, paper, with_row=True)
    with pytest.raises(ValueError, match="earlier version of ivs_drake") as error:
        CampaignFolder.open(tmp_path, params, resume=True, runs=2)
    assert "\n" not in str(error.value) and "redraw_reasons" in str(error.value)
    params = _old_folder(tmp_path, paper, with_row=False)
    with pytest.raises(ValueError, match="earlier version"):  # its header still says so
        CampaignFolder.open(tmp_path, params, resume=True, runs=2)
    (tmp_path / "trials.csv").unlink()  # stopped before its first row: resumable
    folder = CampaignFolder.open(tmp_path, params, resume=True, runs=2)
    assert folder.rows == []
    folder.close()
    stratified = {**params, "ranges": PoseRanges(stratify_roll=True).to_dict()}
    with pytest.raises(ValueError, match="differs in ranges"):
        CampaignFolder.open(tmp_path, stratified, resume=True, runs=2)


def test_initial_rotation_is_the_angle_of_R_DC(paper):
    """With a desired camera rolled 8 deg about its optical axis (R_TD != I), the rows'
    initial_rotation_deg is the angle of R_TD^T R_TC (scipy), not of R_TC."""
    rolled = with_overrides(paper, **{"poses.X_TD.thetau_rad": [0.0, 0.0, math.radians(8.0)]})
    rows = run_campaign(rolled, trials=3, seed=1, controllers=["pbvs"], workers=1,
                        simulate=_no_run)
    R_TD = Rotation.from_matrix(rolled.X_TD()[:3, :3])
    for row in rows:
        R_TC = Rotation.from_rotvec([row[f"thetau_TC_{a}_rad"] for a in "xyz"])
        assert row["initial_rotation_deg"] == pytest.approx(
            math.degrees((R_TD.inv() * R_TC).magnitude()), abs=1e-6)
        assert abs(row["initial_rotation_deg"] - math.degrees(R_TC.magnitude())) > 0.1
