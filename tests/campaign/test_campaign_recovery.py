"""Campaigns that lose nothing, each provoked for real: worker
processes that die (SIGKILL, os._exit), SIGINT and SIGTERM sent to the command, --resume, an
unwritable or full --out, a Dask cluster whose last worker is killed, a campaign whose every
trial crashes."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from ivs_drake.campaign import COLUMNS, PoseRanges, campaign_params, run_campaign, write_outputs
from ivs_drake.campaign.rows import row_key
from ivs_drake.campaign.sampling import trial_noise_seed
from ivs_drake.campaign.store import CampaignFolder, read_rows
from ivs_drake.campaign.summary import write_csv
from ivs_drake.campaign.sweeps import sweep_levels
from ivs_drake.campaign.trials import simulate_drake
from ivs_drake.scenario import load_scenario, with_overrides

SEED = 0


@pytest.fixture(scope="module")
def scenario():
    # eps 0.04: the same plan outcomes 3-4x faster (docs/method.md sec. 9.8)
    return with_overrides(load_scenario("paper"), **{"planner.eps": 0.04})


@pytest.fixture(scope="module")
def reference(scenario):
    """Three ibvs-desired rows, run in this process (no pool)."""
    return run_campaign(scenario, trials=3, seed=SEED, controllers=["ibvs-desired"], workers=1)


def _is_trial(scenario, trial):
    return scenario.noise_seed == trial_noise_seed(SEED, trial)


def sigkill_in_trial_1(scenario, mode, controller, potentials):
    """A simulation hook (picklable: top level) whose process is SIGKILLed in trial 1."""
    if _is_trial(scenario, 1):
        os.kill(os.getpid(), signal.SIGKILL)
    return simulate_drake(scenario, mode, controller, potentials)


def exit_in_trial_1(scenario, mode, controller, potentials):
    """A simulation hook whose process ends with os._exit(3) in trial 1."""
    if _is_trial(scenario, 1):
        os._exit(3)
    return simulate_drake(scenario, mode, controller, potentials)


def always_crash(scenario, mode, controller, potentials):
    raise RuntimeError("injected crash")


def _same(got, want):
    return {k: got[k] for k in COLUMNS if k != "wall_time_s"} == \
        {k: want[k] for k in COLUMNS if k != "wall_time_s"}


@pytest.mark.parametrize("hook, how", [(sigkill_in_trial_1, "killed by SIGKILL"),
                                       (exit_in_trial_1, "exit code 3")])
def test_a_dead_worker_costs_only_its_own_trial(scenario, reference, hook, how):
    seen = []
    rows = run_campaign(scenario, trials=3, seed=SEED, controllers=["ibvs-desired"], workers=2,
                        simulate=hook, on_row=seen.append)
    assert [r["error"] for r in rows] == [
        None, f"worker process died while running this trial ({how})", None]
    assert rows[1]["status"] == "error" and rows[1]["success"] is False
    assert _same(rows[0], reference[0]) and _same(rows[2], reference[2])  # retried, not lost
    assert sorted(map(row_key, seen)) == sorted(map(row_key, rows))  # each row once


def test_rows_reach_on_row_as_they_finish_and_skip_leaves_finished_rows_out(scenario,
                                                                             reference):
    seen, progress = [], []
    rows = run_campaign(scenario, trials=3, seed=SEED, controllers=["ibvs-desired"], workers=1,
                        skip={row_key(reference[0]), row_key(reference[2])},
                        on_row=seen.append, progress=lambda *done: progress.append(done))
    assert seen == rows and len(rows) == 1 and _same(rows[0], reference[1])
    assert progress == [(2, 3), (3, 3)]


def test_a_campaign_whose_every_trial_errors_writes_its_summary(scenario, tmp_path):
    levels = sweep_levels(scenario, ["dstar"])
    rows = run_campaign(scenario, trials=2, seed=SEED, controllers=["planned", "pbvs"],
                        workers=1, simulate=always_crash, levels=levels)
    assert {r["status"] for r in rows} == {"error"}
    params = campaign_params(scenario, source="paper", trials=2, seed=SEED, mode="ideal",
                             controllers=["planned", "pbvs"], ranges=PoseRanges(), workers=1,
                             scheduler=None, levels=levels)
    paths = write_outputs(rows, params, tmp_path)
    assert set(paths) == {"trials.csv", "summary.md", "summary.png", "sweeps.png",
                          "campaign.json"}
    for name in ("summary.png", "sweeps.png"):
        assert paths[name].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"| planned | {2 * len(levels)} | 0 (0 %)" in paths["summary.md"].read_text()
    assert "RuntimeError: injected crash" in paths["summary.md"].read_text()


def test_trials_csv_reads_back_typed_without_a_row_cut_short(reference, tmp_path):
    path = write_csv(reference, tmp_path / "trials.csv")
    whole = path.read_text()
    path.write_text(whole + whole.splitlines(keepends=True)[1][:40])  # a kill mid-write
    back = read_rows(path)
    assert len(back) == len(reference)
    for got, want in zip(back, reference):
        assert got == {k: (None if v == "" else v) for k, v in want.items()}


# --- the command line, as a user runs it -------------------------------------------------


def _campaign(*args, **popen):
    return subprocess.Popen([sys.executable, "-m", "ivs_drake", "campaign", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def _run(*args, timeout=120, **kwargs):
    return subprocess.run([sys.executable, "-m", "ivs_drake", "campaign", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, check=False, **kwargs)


def _wait_for_rows(path: Path, rows: int, process, timeout_s=60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and len(path.read_text().splitlines()) > rows:
            return
        assert process.poll() is None, process.communicate()
        time.sleep(0.02)
    raise AssertionError(f"{path}: fewer than {rows} rows after {timeout_s} s")


def _last_line(stderr: str) -> str:
    return stderr.replace("\r", "\n").strip().splitlines()[-1]


def _pgid(process):
    try:
        return os.getpgid(process.pid)
    except OSError:
        return None


def _group_gone(pgid, timeout_s=10.0) -> bool:
    """True when no process of the process group is left (zombies aside) within timeout_s."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        left = [p for p in psutil.process_iter(["status"]) if _pgid(p) == pgid
                and p.info["status"] != psutil.STATUS_ZOMBIE]
        if not left:
            return True
        time.sleep(0.1)
    return False


def _restore_sigint():  # a test run from a background job inherits SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigterm_keeps_every_finished_row_and_stops_the_workers(tmp_path):
    out = tmp_path / "c"
    args = ("--trials", 8, "--mode", "ideal", "--controllers", "planned", "--workers", 2,
            "--out", out)
    process = _campaign(*args)
    _wait_for_rows(out / "trials.csv", 1, process)
    workers = psutil.Process(process.pid).children(recursive=True)
    assert len(workers) >= 2
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 128 + signal.SIGTERM, stderr
    kept = read_rows(out / "trials.csv")
    assert 1 <= len(kept) < 8
    assert _last_line(stderr) == (f"ivs-drake: interrupted by SIGTERM; {len(kept)} of 8 runs "
                                  f"kept in {out / 'trials.csv'} (--resume continues the "
                                  "campaign)")
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive, [p.cmdline() for p in alive]  # no orphan


def test_sigint_then_resume_loses_nothing_and_runs_nothing_twice(tmp_path):
    out = tmp_path / "c"
    args = ("--trials", 8, "--mode", "ideal", "--controllers", "ibvs-desired", "--workers", 2,
            "--out", out)
    process = _campaign(*args, process_group=0, preexec_fn=_restore_sigint)
    _wait_for_rows(out / "trials.csv", 1, process)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C does: the whole process group
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 128 + signal.SIGINT, stderr
    assert "ivs-drake: interrupted by SIGINT" in _last_line(stderr)
    assert _group_gone(process.pid), [p.cmdline() for p in psutil.process_iter()
                                      if _pgid(p) == process.pid]  # every worker is gone
    kept = (out / "trials.csv").read_text().splitlines()[1:]
    assert 1 <= len(kept) < 8 and f"{len(kept)} of 8 runs kept" in _last_line(stderr)
    assert json.loads((out / "campaign.json").read_text())["complete"] is False

    again = _run(*args)
    assert again.returncode == 2 and "--resume" in again.stderr  # not overwritten

    done = _run(*args, "--workers", 1, "--resume")  # how it runs may differ
    assert done.returncode == 0, done.stderr
    assert f"resumed: {len(kept)} of 8 runs already done" in done.stderr
    final = (out / "trials.csv").read_text().splitlines()[1:]
    assert sorted(int(line.split(",")[0]) for line in final) == list(range(8))
    assert set(kept) <= set(final)  # byte for byte, wall time too: not run again
    assert json.loads((out / "campaign.json").read_text())["complete"] is True


def test_resume_refuses_other_parameters_and_an_empty_folder(tmp_path):
    out = tmp_path / "c"
    args = ("--trials", 1, "--mode", "ideal", "--controllers", "ibvs-desired", "--workers", 1)
    assert _run(*args, "--out", out).returncode == 0
    before = (out / "trials.csv").read_text()
    for changed, named in ((("--trials", 2), "trials: 2 here, 1 in the folder"),
                           (("--seed", 4), "seed: 4 here, 0 in the folder"),
                           (("--radius-m", 0.02), "ranges")):
        refused = _run(*args, *changed, "--out", out, "--resume")
        assert refused.returncode == 2 and named in refused.stderr, refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1
    nothing = _run(*args, "--out", tmp_path / "empty", "--resume")
    assert nothing.returncode == 2 and "no campaign to resume" in nothing.stderr
    same = _run(*args, "--workers", 2, "--out", out, "--resume")  # how it runs may differ
    assert same.returncode == 0 and "resumed: 1 of 1 runs" in same.stderr
    assert (out / "trials.csv").read_text() == before


def _in_a_mount_namespace(options: str, fill: bool, *args):
    """Run the campaign with --out on a fresh tmpfs mounted with ``options`` (a user and
    mount namespace: no privilege needed), filled first when ``fill``: --out is the
    mount itself when it is read-only, a folder to create in it otherwise. Its result,
    and what --out holds afterwards on the stderr's last line."""
    if shutil.which("unshare") is None or subprocess.run(
            ["unshare", "-rm", "true"], capture_output=True, check=False).returncode != 0:
        pytest.skip("unshare -rm (user namespaces) is not available here")
    script = ('d=$(mktemp -d) && mount -t tmpfs -o "$0" tmpfs "$d" || exit 99; '
              '[ "$1" = fill ] && cat /dev/zero > "$d/fill" 2>/dev/null; o="$d/c"; '
              'case "$0" in ro*) o="$d";; esac; shift 1; '
              '"$@" --out "$o"; rc=$?; echo "holds: $(ls -A "$o" 2>/dev/null)" >&2; exit $rc')
    return subprocess.run(
        ["unshare", "-rm", "sh", "-c", script, options, "fill" if fill else "no", sys.executable, "-m", "ivs_drake", "campaign",
         *map(str, args)], capture_output=True, text=True, timeout=60, check=False)


@pytest.mark.parametrize("options, fill, reason", [
    ("ro,size=4m", False, "cannot write there (Read-only file system)"),
    ("size=256k", True, "cannot write there (No space left on device)"),
    ("size=1m", False, "MB free on its disk; a campaign of 500 runs needs about")])
def test_an_unwritable_or_full_out_is_refused_before_any_work(options, fill, reason):
    start = time.perf_counter()
    out = _in_a_mount_namespace(options, fill, "--trials", 100, "--mode", "ideal")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.splitlines()
    assert len(lines) == 2 and lines[1] == "holds: ", out.stderr  # nothing was written
    assert lines[0].startswith("ivs-drake: error: --out ") and reason in lines[0], lines[0]
    assert time.perf_counter() - start < 15  # no trial ran


def test_a_disk_that_fills_up_mid_campaign_keeps_every_row_written(tmp_path):
    if shutil.which("unshare") is None or subprocess.run(
            ["unshare", "-rm", "true"], capture_output=True, check=False).returncode != 0:
        pytest.skip("unshare -rm (user namespaces) is not available here")
    script = ('d=$(mktemp -d) && mount -t tmpfs -o size=3m tmpfs "$d" || exit 99; '
              'copy="$0"; "$@" --out "$d/c" & pid=$!; '
              'until [ "$(cat "$d/c/trials.csv" 2>/dev/null | wc -l)" -ge 2 ]; do sleep 0.02; '
              'done; cat /dev/zero > "$d/fill" 2>/dev/null; wait $pid; rc=$?; '
              'cp "$d/c/trials.csv" "$copy"; exit $rc')
    copy = tmp_path / "trials.csv"  # trials.csv as the campaign left it, out of the tmpfs
    command = [sys.executable, "-m", "ivs_drake", "campaign", "--trials", "24", "--mode",
               "ideal", "--controllers", "ibvs-desired", "--workers", "2"]
    out = subprocess.run(["unshare", "-rm", "sh", "-c", script, str(copy), *command],
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 3, out.stderr
    kept = read_rows(copy)
    last = _last_line(out.stderr)
    assert "(No space left on device)" in last and f"{len(kept)} of 24 runs kept" in last, last
    assert 1 <= len(kept) < 24
    assert sorted(map(row_key, kept)) == sorted({row_key(row) for row in kept})


def test_dask_fails_within_the_timeout_when_the_last_worker_is_gone(tmp_path):
    pytest.importorskip("distributed")
    dask = Path(sys.executable).parent / "dask"
    info = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", info], **quiet)
    worker = None
    try:
        deadline = time.monotonic() + 30
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-nanny",
                                   "--no-dashboard"], **quiet)
        out = tmp_path / "c"
        process = _campaign("--trials", 8, "--mode", "ideal", "--controllers", "planned",
                            "--scheduler", address, "--scheduler-timeout-s", 3, "--out", out)
        _wait_for_rows(out / "trials.csv", 1, process)
        worker.kill()  # the last (only) worker is gone
        killed = time.monotonic()
        _, stderr = process.communicate(timeout=30)
        assert time.monotonic() - killed < 3 + 4
        assert process.returncode == 3, stderr
        kept = read_rows(out / "trials.csv")
        assert 1 <= len(kept) < 8
        assert _last_line(stderr) == (
            f"ivs-drake: error: the Dask scheduler has had no worker for 3 s; {len(kept)} of 8 "
            f"runs kept in {out / 'trials.csv'} (--resume continues the campaign)")
    finally:
        for process in (worker, scheduler):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()


def test_the_folder_api_appends_rows_as_they_come(reference, tmp_path):
    params = {"controllers": ["ibvs-desired"], "trials": 3}
    folder = CampaignFolder.open(tmp_path, params, resume=False, runs=3)
    for row in reversed(reference):
        folder.append(row)
        assert len(read_rows(tmp_path / "trials.csv")) == len(folder.rows)  # flushed
    folder.finish()
    with (tmp_path / "trials.csv").open() as stream:
        assert [int(r["trial"]) for r in csv.DictReader(stream)] == [0, 1, 2]  # sorted


@pytest.fixture
def resumable(scenario, reference, tmp_path):
    """A folder holding the campaign of ``reference`` (3 trials of ibvs-desired), stopped
    after its first two rows; its parameters."""
    params = campaign_params(scenario, source="paper", trials=3, seed=SEED, mode="ideal",
                             controllers=["ibvs-desired"], ranges=PoseRanges(), workers=1,
                             scheduler=None)
    folder = CampaignFolder.open(tmp_path, params, resume=False, runs=3)
    for row in reference[:2]:
        folder.append(row)
    folder.close()
    return tmp_path, params


def _append_row(path: Path, row: dict) -> None:
    with path.open("a", newline="") as stream:
        csv.DictWriter(stream, fieldnames=COLUMNS).writerow(
            {key: "" if row.get(key) is None else row[key] for key in COLUMNS})


@pytest.mark.parametrize("change, words", [
    ({"trial": 99}, "the row of trial 99, ibvs-desired: trial 99 is not in 0..2"),
    ({"trial": 2, "controller": "pbvs"},
     "the row of trial 2, pbvs: the controller 'pbvs' is not one of the campaign's"),
    ({"trial": 2, "sweep": "dstar", "level": "x0.5"},
     "the sweep level (dstar, x0.5) is not one of the campaign's"),
    ({"trial": 2, "seed": 7}, "its seed 7 is not the campaign's 0"),
    ({"trial": 2, "mode": "rendered"}, "its mode 'rendered' is not the campaign's 'ideal'"),
    ({"trial": 2}, "its noise seed"),  # trial 0's noise seed under trial 2's number
])
def test_resume_refuses_rows_of_another_campaign(resumable, reference, change, words):
    """A row that is not one of the campaign's was counted as done ("resumed: 10 of 8")."""
    out, params = resumable
    _append_row(out / "trials.csv", {**reference[0], **change})
    with pytest.raises(ValueError) as refused:
        CampaignFolder.open(out, params, resume=True, runs=3)
    message = str(refused.value)
    assert message.startswith(f"{out / 'trials.csv'}: ") and words in message, message
    assert message.endswith(": it belongs to another campaign; choose another --out")
    assert "\n" not in message
    lines = (out / "trials.csv").read_text().splitlines(keepends=True)
    (out / "trials.csv").write_text("".join(lines[:3]))  # without that row: it resumes
    assert CampaignFolder.open(out, params, resume=True, runs=3).resumed == 2


def test_resume_refuses_a_field_beyond_the_csv_limit(resumable, reference):
    out, params = resumable
    _append_row(out / "trials.csv", {**reference[2], "message": "x" * 200_000})
    with pytest.raises(ValueError, match=r"trials\.csv: line 4: not a row of this version's "
                                         r"trials\.csv \(field larger than field limit"):
        CampaignFolder.open(out, params, resume=True, runs=3)


@pytest.mark.parametrize("text, words", [
    ("null", "not a campaign's record, got null: choose another --out"),
    ("[1, 2]", "not a campaign's record, got [1, 2]"),
    ('"paper"', "not a campaign's record, got \"paper\""),
    ('{"seed": 0,', "unreadable (Expecting property name enclosed in double quotes"),
    ("[" * 100_000 + "]" * 100_000, "unreadable (maximum recursion depth exceeded"),
    ("\udcff", "unreadable ("),
])
def test_resume_refuses_a_damaged_campaign_json(resumable, text, words):
    out, params = resumable
    (out / "campaign.json").write_text(text, errors="surrogateescape")
    with pytest.raises(ValueError) as refused:
        CampaignFolder.open(out, params, resume=True, runs=3)
    message = str(refused.value)
    assert message.startswith(f"{out / 'campaign.json'}: ") and words in message, message
    assert "\n" not in message and len(message) < 300


def test_the_command_refuses_a_resume_with_a_foreign_row_in_one_line(tmp_path):
    out = tmp_path / "c"
    args = ("--trials", 2, "--mode", "ideal", "--controllers", "ibvs-desired", "--workers", 1,
            "--out", out)
    assert _run(*args).returncode == 0
    rows = read_rows(out / "trials.csv")
    _append_row(out / "trials.csv", {**rows[0], "trial": 99})
    refused = _run(*args, "--resume")
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr == (f"ivs-drake: error: --out {out / 'trials.csv'}: the row of trial "
                              "99, ibvs-desired: trial 99 is not in 0..1: it belongs to another "
                              "campaign; choose another --out\n")


def test_a_campaign_json_from_before_the_run_section_resumes(resumable):
    """A campaign.json written before the scenario had its run section (run.mode) resumes:
    its mode is the campaign's; another mode there is still refused."""
    folder, params = resumable
    path = folder / "campaign.json"
    recorded = json.loads(path.read_text())
    assert recorded["scenario_data"].pop("run") == {"mode": "rendered"}
    path.write_text(json.dumps(recorded))
    mine = {**params, "scenario_data": {**params["scenario_data"], "run": {"mode": "ideal"}}}
    CampaignFolder.open(folder, mine, resume=True, runs=3).close()
    with pytest.raises(ValueError, match="scenario_data"):
        CampaignFolder.open(folder, params, resume=True, runs=3)
