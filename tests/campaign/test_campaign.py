"""Campaigns: the pose distribution, seeding, parallel runners, outputs and the CLI."""

import csv
import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy import stats

from ivs_drake.campaign import (
    COLUMNS,
    PoseRanges,
    campaign_params,
    run_campaign,
    summarize,
    trial_scenario,
    write_outputs,
)
from ivs_drake.campaign.sampling import draw_candidate, trial_noise_seed
from ivs_drake.campaign.summary import write_csv
from ivs_drake.campaign.trials import simulate_drake
from ivs_drake.core.pose import look_at
from ivs_drake.scenario import load_scenario, with_overrides

SEED, TRIALS, CONTROLLERS = 0, 3, ["planned", "ibvs-desired"]


@pytest.fixture(scope="module")
def scenario():
    # eps 0.04: the same plan outcomes 3-4x faster (docs/method.md sec. 9.8)
    return with_overrides(load_scenario("paper"), **{"planner.eps": 0.04})


@pytest.fixture(scope="module")
def local_rows(scenario):
    kwargs = {"trials": TRIALS, "seed": SEED, "mode": "ideal", "controllers": CONTROLLERS}
    return (run_campaign(scenario, workers=1, **kwargs),
            run_campaign(scenario, workers=2, **kwargs))


def _measured(scenario, X_TC):
    """(offset_m, tilt_deg, roll_deg) measured on a pose, from the scenario's geometry."""
    p_TC, R_TC = X_TC[:3, 3], X_TC[:3, :3]
    offset = np.linalg.norm(p_TC - scenario.X_TC_initial()[:3, 3])
    aim = scenario.p_TM().mean(axis=0) - p_TC
    tilt = math.degrees(math.acos(np.clip(R_TC[:, 2] @ aim / np.linalg.norm(aim), -1, 1)))
    R_rel = look_at(p_TC, p_TC + R_TC[:, 2])[:3, :3].T @ R_TC  # a rotation about z only
    assert np.allclose(R_rel[2], [0, 0, 1], atol=1e-9)
    return offset, tilt, math.degrees(math.atan2(R_rel[1, 0], R_rel[0, 0]))


def test_poses_are_seeded_per_trial_whatever_the_order(scenario):
    ranges = PoseRanges()
    later_first = [trial_scenario(scenario, 7, i, ranges)[1] for i in (3, 1)]
    in_order = [trial_scenario(scenario, 7, i, ranges)[1] for i in (1, 3)]
    assert np.array_equal(later_first[0].X_TC, in_order[1].X_TC)
    assert np.array_equal(later_first[1].X_TC, in_order[0].X_TC)
    assert not np.allclose(in_order[0].X_TC, in_order[1].X_TC)
    assert not np.allclose(trial_scenario(scenario, 8, 1, ranges)[1].X_TC, in_order[0].X_TC)
    drawn, _ = trial_scenario(scenario, 7, 1, ranges)
    assert drawn.noise_seed == trial_noise_seed(7, 1) != trial_noise_seed(7, 3)


def test_drawn_poses_respect_the_ranges_and_see_every_mark(scenario):
    ranges = PoseRanges(radius_m=0.08, tilt_deg=6.0, roll_deg=120.0)
    K, w, h = scenario.camera.intrinsics().K, scenario.camera.width_px, scenario.camera.height_px
    rolls = []
    for trial in range(30):
        drawn, pose = trial_scenario(scenario, 1, trial, ranges)
        X_TC = drawn.X_TC_initial()
        assert np.allclose(X_TC, pose.X_TC, atol=1e-12)
        offset, tilt, roll = _measured(scenario, X_TC)
        assert offset <= ranges.radius_m + 1e-12 and tilt <= ranges.tilt_deg + 1e-9
        assert abs(roll) <= ranges.roll_deg + 1e-9
        assert np.allclose([offset, tilt, roll], [pose.offset_m, pose.tilt_deg, pose.roll_deg],
                           atol=1e-7)
        p_CM = (scenario.p_TM() - X_TC[:3, 3]) @ X_TC[:3, :3]
        assert np.all(p_CM[:, 2] > 0)  # the look-at keeps the target in front
        uv = p_CM[:, :2] / p_CM[:, 2:] @ K[:2, :2].T + K[:2, 2]
        assert np.all((uv >= 0) & (uv <= [w, h]))
        rolls.append(roll)
    assert max(np.abs(rolls)) > 0.5 * ranges.roll_deg  # the range is used, not just bounded


def test_candidates_follow_the_documented_distribution(scenario):
    ranges, rng = PoseRanges(radius_m=0.1, tilt_deg=10.0, roll_deg=170.0), np.random.default_rng(3)
    p0, aim = scenario.X_TC_initial()[:3, 3], scenario.p_TM().mean(axis=0)
    draws = np.array([_measured(scenario, draw_candidate(rng, p0, aim, ranges)[0])
                      for _ in range(1500)])
    offset, tilt, roll = draws.T
    uniform = stats.uniform(0, 1).cdf
    assert stats.kstest((offset / ranges.radius_m) ** 3, uniform).pvalue > 1e-3  # in volume
    cap = (1 - np.cos(np.radians(tilt))) / (1 - np.cos(np.radians(ranges.tilt_deg)))
    assert stats.kstest(cap, uniform).pvalue > 1e-3  # uniform on the spherical cap
    assert stats.kstest((roll + 170) / 340, uniform).pvalue > 1e-3


def test_refused_poses_are_redrawn_and_counted(scenario):
    wide = PoseRanges(radius_m=0.05, tilt_deg=20.0, roll_deg=170.0)
    poses = [trial_scenario(scenario, 0, trial, wide)[1] for trial in range(10)]
    assert sum(pose.redraws for pose in poses) > 0
    for pose in poses:
        assert _measured(scenario, pose.X_TC)[1] <= 20.0 + 1e-9
    hopeless = PoseRanges(radius_m=0.0, tilt_deg=80.0, max_attempts=2)
    with pytest.raises(ValueError, match="no valid initial pose in 2 attempts"):
        for trial in range(5):
            trial_scenario(scenario, 0, trial, hopeless)


@pytest.mark.parametrize("field, value", [("radius_m", -0.1), ("tilt_deg", 90.0),
                                          ("roll_deg", 181.0), ("roll_deg", math.nan),
                                          ("max_attempts", 0)])
def test_bad_ranges_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        PoseRanges(**{field: value})


@pytest.mark.parametrize("kwargs, match", [
    ({"trials": 0}, "trials"), ({"seed": -1}, "seed"),
    ({"controllers": ["nope"]}, r"controllers\[0\] must be one of 'planned', .*, got 'nope'"),
    ({"controllers": ["pbvs", "pbvs"]}, "controllers: empty or repeated"),
    ({"mode": "fast"}, "mode must be one of"), ({"workers": 0}, "workers")])
def test_bad_campaign_input_is_refused(scenario, kwargs, match):
    args = {"trials": 1, "seed": 0, "controllers": ["planned"], **kwargs}
    with pytest.raises(ValueError, match=match):
        run_campaign(scenario, **args)


def _csv_without_wall_time(rows, path):
    with write_csv(rows, path).open() as stream:
        return [{k: v for k, v in row.items() if k != "wall_time_s"}
                for row in csv.DictReader(stream)]


def test_one_and_two_workers_give_identical_rows(local_rows, tmp_path):
    one, two = local_rows
    assert [(r["trial"], r["controller"]) for r in one] == [
        (t, c) for t in range(TRIALS) for c in CONTROLLERS]
    assert _csv_without_wall_time(one, tmp_path / "1.csv") == \
        _csv_without_wall_time(two, tmp_path / "2.csv")
    assert all(not row["error"] for row in one)


def test_rows_match_a_direct_run_and_the_summary_counts_them(scenario, local_rows, tmp_path):
    rows = local_rows[0]
    drawn, _ = trial_scenario(scenario, SEED, 0, PoseRanges())
    direct = simulate_drake(drawn, "ideal", "planned", "both")  # not through the runner
    assert (rows[0]["status"], rows[0]["frames"]) == (direct.status, len(direct.log["t_s"]))
    assert rows[0]["final_error_px"] == pytest.approx(direct.final_error_px, abs=1e-12)
    params = campaign_params(scenario, source="paper", trials=TRIALS, seed=SEED, mode="ideal",
                             controllers=CONTROLLERS, ranges=PoseRanges(), workers=1,
                             scheduler=None)
    paths = write_outputs(rows, params, tmp_path / "out")
    assert all(path.stat().st_size > 0 for path in paths.values())
    with paths["trials.csv"].open() as stream:
        table = list(csv.DictReader(stream))
    assert list(table[0]) == list(COLUMNS) and len(table) == TRIALS * len(CONTROLLERS)
    record = json.loads(paths["campaign.json"].read_text())
    assert (record["seed"], record["trials"], record["controllers"]) == (SEED, TRIALS, CONTROLLERS)
    assert record["ranges"] == PoseRanges().to_dict() and record["package_version"]
    for controller in CONTROLLERS:
        mine = [r for r in table if r["controller"] == controller]
        ok = [r["status"] == "converged" and r["frames_all_marks_visible"] == r["frames"]
              and r["hidden_frames"] == "0" and float(r["min_joint_limit_margin_rad"]) > 0
              for r in mine]
        assert [r["success"] == "True" for r in mine] == ok
        stats_c = record["summary"][controller]
        assert stats_c["success_rate"] == pytest.approx(sum(ok) / len(mine))
        assert f"| {controller} | {TRIALS} | {sum(ok)} (" in paths["summary.md"].read_text()
    assert summarize(rows) == record["summary"]
    assert 0 < sum(r["success"] for r in rows) < len(rows)  # the seed gives both outcomes


def crash_on_trial_1(scenario, mode, controller, potentials):
    """A simulation hook (picklable: top level) that crashes in trial 1."""
    if scenario.noise_seed == trial_noise_seed(SEED, 1):
        raise RuntimeError("injected crash\nwith a second line")
    return simulate_drake(scenario, mode, controller, potentials)


def test_a_crashing_trial_is_a_failed_row_and_the_others_run(scenario, local_rows):
    rows = run_campaign(scenario, trials=TRIALS, seed=SEED, controllers=["ibvs-desired"],
                        workers=2, simulate=crash_on_trial_1)
    assert [r["error"] for r in rows] == [None, "RuntimeError: injected crash", None]
    assert rows[1]["status"] == "error" and rows[1]["success"] is False
    expected = [r for r in local_rows[0] if r["controller"] == "ibvs-desired"]
    for got, want in ((rows[0], expected[0]), (rows[2], expected[2])):
        assert {k: got[k] for k in COLUMNS if k != "wall_time_s"} == \
            {k: want[k] for k in COLUMNS if k != "wall_time_s"}


def test_dask_local_cluster_gives_the_same_rows(scenario, local_rows, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        rows = run_campaign(scenario, trials=TRIALS, seed=SEED, controllers=CONTROLLERS,
                            client=client)
    assert _csv_without_wall_time(rows, tmp_path / "dask.csv") == \
        _csv_without_wall_time(local_rows[0], tmp_path / "local.csv")


def ivs_drake(*args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "ivs_drake", "campaign", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout, check=False)


@pytest.mark.parametrize("args, match", [(["--trials", "0"], "--trials"),
                                         (["--controllers", "planned", "nope"], "nope"),
                                         (["no_such_scenario"], "no_such_scenario"),
                                         (["--roll-deg", "200"], "roll_deg")])
def test_cli_bad_input_exits_2_with_one_line(args, match, tmp_path):
    out = ivs_drake(*args, "--out", tmp_path)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1 and match in out.stderr


def test_cli_unreachable_scheduler_exits_2_quickly(tmp_path):
    start = time.perf_counter()
    out = ivs_drake("--trials", "1", "--scheduler", "tcp://127.0.0.1:1",
                    "--scheduler-timeout-s", "3", "--out", tmp_path, timeout=30)
    assert time.perf_counter() - start < 10
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "tcp://127.0.0.1:1" in out.stderr


@pytest.mark.parametrize("address, words", [
    ("tls://127.0.0.1:8786", "the scheme 'tls' is not supported: give tcp://HOST:PORT"),
    ("ucx://127.0.0.1:8786", "the scheme 'ucx' is not supported"),
    ("ws://127.0.0.1:8786", "the scheme 'ws' is not supported"),
    ("inproc://x", "the scheme 'inproc' is not supported"),
    ("", "--scheduler: an empty address, got '': give tcp://HOST:PORT, or leave"),
    ("tcp://", "not an address: give tcp://HOST:PORT"),
    ("127.0.0.1", "not an address"),
    ("tcp://127.0.0.1:99999", "not an address"),
    ("tcp://user@host:8786", "not an address"),
])
def test_cli_a_scheduler_address_that_is_not_one_exits_2_at_once(tmp_path, address, words):
    out = ivs_drake("--trials", "1", "--scheduler", address, "--out", tmp_path / "c")
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and words in out.stderr, out.stderr
    assert not (tmp_path / "c").exists()


def test_cli_workers_with_a_scheduler_exit_2():
    out = ivs_drake("--trials", "1", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2")
    assert out.returncode == 2
    assert out.stderr == ("ivs-drake: error: --workers applies to local processes, not with "
                          "--scheduler (the scheduler's workers run the trials)\n")


def test_cli_a_server_that_is_not_a_scheduler_exits_2_within_the_timeout(tmp_path):
    """A plain HTTP server accepts the connection and never answers Dask's handshake: the
    Client waited for minutes."""
    server = subprocess.Popen([sys.executable, "-m", "http.server", "0", "--bind",
                               "127.0.0.1"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              text=True)
    try:
        port = int(server.stdout.readline().split(" port ")[1].split()[0])
        start = time.perf_counter()
        out = ivs_drake("--trials", "1", "--scheduler", f"tcp://127.0.0.1:{port}",
                        "--scheduler-timeout-s", "3", "--out", tmp_path / "c", timeout=60)
        elapsed = time.perf_counter() - start
    finally:
        server.kill()
        server.wait()
    assert out.returncode == 2, out.stderr
    assert out.stderr == (f"ivs-drake: error: scheduler tcp://127.0.0.1:{port}: not reachable "
                          "within 3 s (TimeoutError: a server answers there, but not as a Dask "
                          "scheduler (no handshake))\n")
    assert elapsed < 3 + 8  # the timeout, and the command's start


def test_cli_tiny_campaign_writes_its_files(tmp_path):
    out = ivs_drake("--trials", "2", "--mode", "ideal", "--controllers", "planned",
                    "--workers", "1", "--out", tmp_path / "c")
    assert out.returncode == 0, out.stderr
    assert "2/2 runs" in out.stderr and "planned: " in out.stdout
    assert {p.name for p in (tmp_path / "c").iterdir()} >= {
        "trials.csv", "summary.md", "summary.png", "campaign.json"}
    record = json.loads((tmp_path / "c" / "campaign.json").read_text())
    assert record["controllers"] == ["planned"] and record["trials"] == 2
