"""The results folder (--out): replaced whole or not at all by run and preview, one writer at
a time for every command; the real command in a subprocess, stopped, killed, crashed."""

import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest
import yaml

from ivs_drake.results_folder import FolderBusy, StagedFolder, lock_folder
from ivs_drake.scenario import load_scenario

IVS_DRAKE = (sys.executable, "-m", "ivs_drake")


def ivs_drake(*args):
    return subprocess.run([*IVS_DRAKE, *map(str, args)], capture_output=True, text=True,
                          timeout=600, check=False)


def digests(folder) -> dict[str, str]:
    """{name: sha256} of every file in ``folder`` (none below it in a results folder)."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    """A folder holding an earlier run (potentials none: it fails, fov_exit, and is
    complete), its digests and the wall time of a whole run of the paper (s)."""
    folder = tmp_path_factory.mktemp("earlier") / "run"
    start = time.monotonic()
    assert ivs_drake("run", "--mode", "ideal", "--out", folder).returncode == 0
    run_s = time.monotonic() - start
    assert ivs_drake("run", "--mode", "ideal", "--potentials", "none",
                     "--out", folder).returncode == 3
    return folder, digests(folder), run_s


def _copy(folder, to):
    to.mkdir()
    for path in folder.iterdir():
        (to / path.name).write_bytes(path.read_bytes())
    return to


def _complete_new_run(folder) -> bool:
    """A converged planned run's results, its figures complete (those the metrics name)."""
    names = {p.name for p in folder.iterdir()}
    metrics = json.loads((folder / "metrics.json").read_text())
    return (metrics["potentials"] == "both" and metrics["run"]["status"] == "converged"
            and {"replay.html", "planned_image_trajectories.png", "tracking_error.png",
                 "combined_panels.png"} <= names)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL])
def test_a_run_stopped_at_random_points_keeps_the_earlier_results_or_a_whole_new_set(
        earlier, tmp_path, signum):
    folder, before, run_s = earlier
    rng = random.Random(20 + signum)
    outcomes = []
    for attempt in range(3):
        out = _copy(folder, tmp_path / f"run{attempt}")
        process = subprocess.Popen([*IVS_DRAKE, "run", "--mode", "ideal", "--out", str(out)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(rng.uniform(0.3, 1.1) * run_s)
        process.send_signal(signum)
        stderr = process.communicate(timeout=300)[1]
        assert "Traceback" not in stderr, stderr
        if digests(out) == before:
            outcomes.append("earlier")
        else:
            assert _complete_new_run(out), (attempt, sorted(digests(out)), stderr)
            outcomes.append("new")
        if signum == signal.SIGTERM and process.returncode == 128 + signal.SIGTERM:
            assert stderr.strip().endswith(f"{out} is as it was"), stderr
            assert not list(tmp_path.glob(f".{out.name}.partial-*"))  # removed
    assert "earlier" in outcomes, outcomes  # a stop did land inside the run


def test_a_crashing_run_keeps_the_earlier_results(earlier, tmp_path):
    folder, before, _ = earlier
    data = load_scenario("paper").to_dict()
    # a gain whose twists overflow: the run crashes after its figures, writing metrics.json
    data["control"]["lambda_per_s"] = 1e300
    scenario = tmp_path / "huge_gain.yaml"
    scenario.write_text(yaml.safe_dump(data))
    out = _copy(folder, tmp_path / "run")
    result = ivs_drake("run", scenario, "--mode", "ideal", "--out", out)
    assert result.returncode not in (0, 2, 3), result.stderr  # a crash, not a status
    assert f"its partial output was removed and {out} is as it was" in result.stderr
    assert digests(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([".run.lock", "run", scenario.name])


def test_a_pbvs_run_after_a_planned_run_leaves_no_planned_figure(tmp_path):
    fresh, out = tmp_path / "fresh", tmp_path / "run"
    assert ivs_drake("run", "--mode", "ideal", "--out", out).returncode == 0
    planned = set(digests(out))
    assert ivs_drake("run", "--mode", "ideal", "--controller", "pbvs", "--out", fresh
                     ).returncode == 3
    assert ivs_drake("run", "--mode", "ideal", "--controller", "pbvs", "--out", out
                     ).returncode == 3
    assert set(digests(out)) == set(digests(fresh)) and planned - set(digests(fresh))
    assert json.loads((out / "metrics.json").read_text())["controller"] == "pbvs"


def test_a_second_campaign_into_the_same_folder_is_refused_naming_the_first(tmp_path):
    out = tmp_path / "c"
    args = ("campaign", "--trials", 3, "--controllers", "planned", "--workers", 1,
            "--out", out)
    first = subprocess.Popen([*IVS_DRAKE, *map(str, args), "--seed", "1"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lock = tmp_path / ".c.lock"
        deadline = time.monotonic() + 120
        while not (lock.exists() and lock.read_text()) and first.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(0.5)
        second = ivs_drake(*args, "--seed", 2)
        stdout, stderr = first.communicate(timeout=600)
    finally:
        if first.poll() is None:
            first.kill()
    assert second.returncode == 2, second.stderr
    assert second.stderr.count("\n") == 1 and f"in use by another ivs-drake (pid {first.pid}: "\
        "ivs-drake campaign" in second.stderr and "--seed 1" in second.stderr, second.stderr
    assert first.returncode == 0, stderr
    assert "planned: " in stdout and "/3 succeeded" in stdout, stdout
    rows = (out / "trials.csv").read_text().splitlines()[1:]
    assert len(rows) == 3
    assert json.loads((out / "campaign.json").read_text())["seed"] == 1


@pytest.mark.parametrize("command, marker", [("run", "metrics.json"),
                                             ("preview", "preview.json")])
def test_a_non_empty_folder_that_holds_no_results_is_refused(tmp_path, command, marker):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("a user's file")
    args = (command, "--out", out) + (("--mode", "ideal") if command == "run" else ())
    refused = ivs_drake(*args)
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr.count("\n") == 1 and f"holds files but no {marker}" in refused.stderr
    assert digests(out) == {"notes.txt": hashlib.sha256(b"a user's file").hexdigest()}
    if command == "run":
        replaced = ivs_drake(*args, "--overwrite")
        assert replaced.returncode == 0, replaced.stderr
        assert not (out / "notes.txt").exists() and (out / "metrics.json").is_file()


def test_the_lock_names_its_holder_and_dies_with_it_even_by_sigkill(tmp_path):
    out = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from ivs_drake.results_folder import lock_folder\n"
        f"with lock_folder({str(out)!r}, 'holder'):\n"
        "    print('locked', flush=True); time.sleep(600)")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "locked\n"
        busy = f"in use by another ivs-drake \\(pid {holder.pid}: holder; lock "
        with pytest.raises(FolderBusy, match=busy), lock_folder(out):
            pass
    finally:
        holder.kill()
        holder.wait()
    with lock_folder(out), pytest.raises(FolderBusy, match=f"pid {os.getpid()}: "), \
            lock_folder(out):  # the kernel dropped the killed holder's lock: this one locks
        pass


def test_a_replace_cut_short_is_finished_by_the_next_writer(tmp_path):
    """A kill between moving the earlier folder aside and renaming the new one: the next
    writer puts the earlier one back; a kill after the rename: it removes the old one."""
    out = tmp_path / "run"
    (tmp_path / ".run.old-123").mkdir()
    (tmp_path / ".run.old-123" / "metrics.json").write_text("earlier")
    (tmp_path / ".run.partial-124").mkdir()
    (tmp_path / "x.run.old-1").mkdir()  # another folder's name: left alone
    staged = StagedFolder(out, "metrics.json")
    assert staged.restored and (out / "metrics.json").read_text() == "earlier"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        staged.path.name, "run", "x.run.old-1"]
    (staged.path / "metrics.json").write_text("new")
    (tmp_path / ".run.old-125").mkdir()
    staged.commit()
    again = StagedFolder(out, "metrics.json")
    assert not again.restored and (out / "metrics.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == [again.path.name, "run", "x.run.old-1"]
    again.discard()
    assert (out / "metrics.json").read_text() == "new" and not again.path.exists()
