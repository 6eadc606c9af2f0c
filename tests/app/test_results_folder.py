"""The results folder (--out): replaced whole or not at all by run and preview, one writer at
a time for every command; the real command in a subprocess, stopped, killed, crashed."""

import contextlib
import hashlib
import json
import os
import random
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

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
def short(tmp_path_factory):
    """A short task: the paper's target from a pose near the desired one (a run of 34
    frames with a classic IBVS law, whose results have the fewest figures)."""
    data = load_scenario("paper").to_dict()
    data["name"] = "short"
    data["poses"]["X_TC_initial"] = {"translation_m": [0.05, 0.03, -0.52],
                                     "thetau_rad": [0.05, -0.03, 0.2]}
    path = tmp_path_factory.mktemp("short") / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def earlier(tmp_path_factory, short):
    """A folder holding an earlier run of the short task (ibvs-current), its digests and
    the wall time of a whole run (ibvs-mean, s)."""
    folder = tmp_path_factory.mktemp("earlier") / "run"
    start = time.monotonic()
    assert ivs_drake("run", short, "--mode", "ideal", "--controller", "ibvs-mean",
                     "--out", folder).returncode == 0
    run_s = time.monotonic() - start
    assert ivs_drake("run", short, "--mode", "ideal", "--controller", "ibvs-current",
                     "--out", folder).returncode == 0
    return folder, digests(folder), run_s


def _copy(folder, to):
    to.mkdir()
    for path in folder.iterdir():
        (to / path.name).write_bytes(path.read_bytes())
    return to


def _complete_new_run(folder, controller="ibvs-mean") -> bool:
    """A converged run's results, its figures complete."""
    names = {p.name for p in folder.iterdir()}
    metrics = json.loads((folder / "metrics.json").read_text())
    return (metrics["controller"] == controller and metrics["run"]["status"] == "converged"
            and {"replay.html", "followed_image_trajectories.png", "tracking_error.png",
                 "camera_velocities.png", "last_image.png"} <= names)


#: Stops of a run at random points, per signal.
STOPS = 20


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL])
def test_a_run_stopped_at_random_points_keeps_the_earlier_results_or_a_whole_new_set(
        earlier, short, tmp_path, signum):
    folder, before, run_s = earlier
    rng = random.Random(20 + signum)
    outcomes = []
    for attempt in range(STOPS):
        out = _copy(folder, tmp_path / f"run{attempt}")
        process = subprocess.Popen([*IVS_DRAKE, "run", str(short), "--mode", "ideal",
                                    "--controller", "ibvs-mean", "--out", str(out)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:  # a stop at a random point of the run, or none after its end
            process.wait(timeout=rng.uniform(0.05, 1.5) * run_s)
        except subprocess.TimeoutExpired:
            process.send_signal(signum)
        stderr = process.communicate(timeout=300)[1]
        assert "Traceback" not in stderr, stderr
        if signum == signal.SIGTERM and process.returncode == 128 + signal.SIGTERM:
            assert stderr.strip().endswith(f"{out} is as it was"), stderr
            assert not list(tmp_path.glob(f".{out.name}.partial-*"))  # removed
        if digests(out) == before:
            outcomes.append("earlier")
        else:
            assert _complete_new_run(out), (attempt, sorted(digests(out)), stderr)
            outcomes.append("new")
    assert "earlier" in outcomes, outcomes  # stops did land inside the run


def test_a_hangup_stops_a_run_like_sigterm(earlier, short, tmp_path):
    """The terminal of a run closes (SIGHUP): the earlier results are kept, the partial
    folder removed, exit 129 (before, the run died at once and left its partial folder)."""
    folder, before, _ = earlier
    out = _copy(folder, tmp_path / "run")
    process = subprocess.Popen([*IVS_DRAKE, "run", str(short), "--mode", "ideal", "--out",
                                str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".run.partial-*")) and process.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    process.send_signal(signal.SIGHUP)
    stderr = process.communicate(timeout=120)[1]
    assert process.returncode == 128 + signal.SIGHUP, stderr
    assert stderr.strip().splitlines()[-1] == (f"ivs-drake: interrupted by SIGHUP; its "
                                               f"partial output was removed and {out} is as "
                                               "it was")
    assert digests(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_a_crashing_run_keeps_the_earlier_results(earlier, short, tmp_path):
    folder, before, _ = earlier
    out = _copy(folder, tmp_path / "run")
    # a matplotlib that cannot start: the run crashes inside its results folder
    result = subprocess.run([*IVS_DRAKE, "run", str(short), "--mode", "ideal", "--out",
                             str(out)], capture_output=True, text=True, timeout=600,
                            env={**os.environ, "MPLBACKEND": "no-such-backend"}, check=False)
    assert result.returncode not in (0, 2, 3), result.stderr  # a crash, not a status
    assert f"its partial output was removed and {out} is as it was" in result.stderr
    assert digests(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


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


# ---------------------------------------------------------------- output faults
@contextlib.contextmanager
def _immutable(path):
    """``path`` made immutable (chattr +i: read-only to root too) for the block."""
    if shutil.which("chattr") is None:
        pytest.skip("chattr is missing: no folder can be made read-only to root")
    made = subprocess.run(["chattr", "+i", str(path)], capture_output=True, text=True,
                          check=False)
    if made.returncode != 0:
        reason = "its file system has no immutable flag" if os.geteuid() == 0 else "not root"
        pytest.skip(f"chattr +i {path} failed ({reason}): {made.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["chattr", "-i", str(path)], check=True)


@pytest.mark.parametrize("command, marker", [("run", "metrics.json"),
                                             ("preview", "preview.json")])
def test_a_read_only_folder_is_refused_and_left_as_it_was(tmp_path, short, command, marker):
    out = tmp_path / "results"
    out.mkdir()
    (out / marker).write_text("{}")
    args = (command, short, "--out", out) + (("--mode", "ideal") if command == "run" else ())
    with _immutable(out):
        refused = ivs_drake(*args)
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr == (f"ivs-drake: error: --out {out}: a read-only folder: it cannot "
                              "be replaced (make it writable, or choose another --out)\n")
    assert digests(out) == {marker: hashlib.sha256(b"{}").hexdigest()}
    assert sorted(p.name for p in tmp_path.iterdir()) == [".results.lock", "results"]


def test_a_replace_that_fails_puts_the_earlier_results_back(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text("earlier")
    staged = StagedFolder(out, "metrics.json")
    (staged.path / "metrics.json").write_text("new")
    # the earlier folder is moved aside, then the immutable new one cannot be renamed
    with _immutable(staged.path), pytest.raises(PermissionError):
        staged.commit()
    assert not staged.committed and (out / "metrics.json").read_text() == "earlier"
    staged.discard()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_results_file_that_is_a_folder_is_refused(tmp_path, short):
    out = tmp_path / "run"
    (out / "metrics.json").mkdir(parents=True)
    refused = ivs_drake("run", short, "--mode", "ideal", "--out", out)
    assert refused.returncode == 2, refused.stderr
    assert refused.stderr.count("\n") == 1, refused.stderr
    assert f"--out {out}: its metrics.json is not a file" in refused.stderr
    assert [p.name for p in out.iterdir()] == ["metrics.json"]


def _in_a_small_disk(script: str, size: str, tmp_path, **env):
    """Run the shell ``script`` in a user and mount namespace of its own (no privilege
    needed), $DISK a fresh tmpfs of ``size``: the real command on a small disk. Its
    CompletedProcess."""
    if shutil.which("unshare") is None or subprocess.run(
            ["unshare", "-rm", "true"], capture_output=True, check=False).returncode != 0:
        pytest.skip("unshare -rm (user namespaces) is not available here")
    disk = tmp_path / "disk"
    disk.mkdir()
    body = f'set -e\nmount -t tmpfs -o size={size} tmpfs "$DISK"\n{script}'
    return subprocess.run(["unshare", "-rm", "sh", "-c", body], capture_output=True, text=True,
                          timeout=600, check=False, env={**os.environ, "DISK": str(disk),
                                                         "IVS": shlex.join(IVS_DRAKE), **env})


def test_a_run_into_a_disk_too_small_is_refused_before_it_runs(tmp_path, short):
    done = _in_a_small_disk('$IVS run "$SHORT" --mode ideal --out "$DISK/run" || echo "rc=$?"',
                            "2m", tmp_path, SHORT=str(short))
    assert done.stdout.strip() == "rc=2", (done.stdout, done.stderr)
    assert re.fullmatch(r"ivs-drake: error: --out \S+/disk/run: 2\.\d\d MB free on its disk; a "
                        r"run writes up to about 20 MB\n", done.stderr), done.stderr


def test_a_disk_that_fills_up_during_a_run_leaves_the_earlier_results(tmp_path, short, earlier):
    folder, before, _ = earlier
    kept = tmp_path / "kept"
    script = f'''
cp -r "{folder}" "$DISK/run"
$IVS run "$SHORT" --mode ideal --controller ibvs-mean --out "$DISK/run" 2> "$ERR" &
pid=$!
while ! ls -d "$DISK"/.run.partial-* > /dev/null 2>&1; do sleep 0.02; done
dd if=/dev/zero of="$DISK/filler" bs=1M > /dev/null 2>&1 || true
code=0; wait $pid || code=$?
rm "$DISK/filler"
ls -A "$DISK"
cp -r "$DISK/run" "{kept}"
echo "rc=$code"
'''
    done = _in_a_small_disk(script, "40m", tmp_path, SHORT=str(short),
                            ERR=str(tmp_path / "stderr"))
    stderr = (tmp_path / "stderr").read_text()
    assert done.stdout.split() == [".run.lock", "run", "rc=1"], (done.stdout, done.stderr, stderr)
    last = stderr.strip().splitlines()[-1]
    assert re.fullmatch(r"ivs-drake: error: the results could not be written \(No space left "
                        r"on device(: \S+\.run\.partial-\d+/\S+)?\); its partial output was "
                        r"removed and \S+/disk/run is as it was", last), stderr
    assert "Traceback" not in stderr and stderr.count("error") == 1, stderr
    assert digests(kept) == before


@pytest.mark.parametrize("args", [("scenarios",), ("preview", "--out", "OUT")])
def test_stdout_on_a_full_disk_ends_with_one_line(tmp_path, args):
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    args = [str(tmp_path / "p") if arg == "OUT" else arg for arg in args]
    with open("/dev/full", "w") as full:
        done = subprocess.run([*IVS_DRAKE, *args], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=600, check=False)
    assert done.returncode == 1, done.stderr
    assert done.stderr.endswith("ivs-drake: error: cannot write to stdout (No space left on "
                                "device)\n") and "Traceback" not in done.stderr, done.stderr
    if args[0] == "preview":  # written before the summary lines
        assert (tmp_path / "p" / "preview.json").is_file()
