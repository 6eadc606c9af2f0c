"""Progress on long work, as a user sees it: the run's expected end and the campaign's ETA,
on a terminal (a pseudo-terminal: one line rewritten in place) and in a log (a pipe: a
line every few seconds), and `ivs-drake scenarios` with whole descriptions."""

import json
import os
import pty
import re
import subprocess
import sys
import threading

from ivs_drake.scenario import builtin_scenarios, load_scenario

RUN_LINE = re.compile(r"t = +([\d.]+) s of about ([\d.]+) s \((\d+:\d\d left; )?at most "
                      r"([\d.]+) s\)")


def ivs_drake(*args, every_s=None, tty=False):
    """(returncode, stdout, stderr) of the command; stderr a pseudo-terminal when tty."""
    env = dict(os.environ)
    env.pop("IVS_DRAKE_PROGRESS_EVERY_S", None)
    if every_s is not None:
        env["IVS_DRAKE_PROGRESS_EVERY_S"] = str(every_s)
    command = [sys.executable, "-m", "ivs_drake", *map(str, args)]
    if not tty:
        out = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600,
                             check=False)
        return out.returncode, out.stdout, out.stderr
    master, slave = pty.openpty()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=slave,
                            stdin=subprocess.DEVNULL, env=env)
    os.close(slave)
    chunks = []

    def read():  # drain the terminal while the command runs (its buffer is small)
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:  # the other end closed
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=read)
    reader.start()
    stdout, _ = proc.communicate(timeout=600)
    reader.join()
    os.close(master)
    return proc.returncode, stdout.decode(), b"".join(chunks).decode().replace("\r\n", "\n")


def test_run_progress_shows_the_expected_end_not_the_timeout_in_a_log(tmp_path):
    code, _, err = ivs_drake("run", "paper", "--mode", "ideal", "--out", tmp_path, every_s=0.2)
    assert code == 0, err
    assert "\r" not in err
    lines = [m for m in map(RUN_LINE.search, err.splitlines()) if m]
    assert len(lines) >= 2, err  # a line per interval, each a line of its own
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    expected_end = float(lines[0].group(2))
    horizon = float(lines[0].group(4))
    scenario = load_scenario("paper")
    # the run converges when expected: at the end of the path plus the hold (+ a frame)
    assert abs(metrics["run"]["sim_time_s"] - expected_end) <= 2 * scenario.camera.period_s
    hold, timeout = scenario.control.converged_hold_s, scenario.control.timeout_s
    assert abs(horizon - (expected_end - hold + timeout)) <= 0.11  # both printed to 0.1 s
    assert any(m.group(3) for m in lines[1:])  # the wall-clock time left, once measured


def test_run_progress_on_a_terminal_is_one_line_rewritten(tmp_path):
    code, out, err = ivs_drake("run", "paper", "--mode", "ideal", "--out", tmp_path, tty=True)
    assert code == 0, err
    assert err.count("\r  t = ") >= 2, repr(err)
    progress = err[err.index("\r  t = "):]
    assert "\n" in progress and RUN_LINE.search(progress)  # the line ends before what follows
    assert out.strip().splitlines()[-1].startswith("converged")


def test_campaign_bar_in_a_log_is_lines_with_an_eta(tmp_path):
    args = ("campaign", "--trials", "3", "--controllers", "ibvs-desired", "--workers", "1")
    code, _, err = ivs_drake(*args, "--out", tmp_path / "a", every_s=0)
    assert code == 0, err
    assert "\r" not in err
    bars = [line for line in err.splitlines() if line.startswith("[")]
    assert [line.split("] ")[1].split(" runs")[0] for line in bars] == \
        ["0/3", "1/3", "2/3", "3/3"]
    for line in bars[1:3]:
        assert re.search(r"\d+:\d\d elapsed, about \d+:\d\d left \(ETA \d\d:\d\d\)$", line), line
    assert re.search(r"3/3 runs, \d+:\d\d elapsed$", bars[-1])
    # by default a log gets a line every few seconds: here the first and the last state
    code, _, err = ivs_drake(*args, "--out", tmp_path / "b")
    bars = [line for line in err.splitlines() if line.startswith("[")]
    assert code == 0 and "\r" not in err and bars[0].endswith("0/3 runs") and "3/3" in bars[-1]
    assert len(bars) < 4


def test_campaign_bar_on_a_terminal_is_rewritten_with_an_eta(tmp_path):
    # planned runs (a plan each: seconds) outlast the bar's 0.25 s between updates
    code, out, err = ivs_drake("campaign", "--trials", "3", "--controllers", "planned",
                               "--workers", "1", "--out", tmp_path, tty=True)
    assert code == 0, err
    assert err.count("\r[") >= 3 and "ETA" in err
    assert re.search(r"\r\[#+\] 3/3 runs, \d+:\d\d elapsed *\n", err), repr(err)
    assert "planned:" in out


def test_scenarios_shows_whole_descriptions():
    out = subprocess.run([sys.executable, "-m", "ivs_drake", "scenarios"], capture_output=True,
                         text=True, timeout=120, check=True).stdout
    entries = re.split(r"\n(?=\S)", out.strip())
    assert [entry.split()[0] for entry in entries] == builtin_scenarios()
    for entry in entries:
        name, text = entry.split(None, 1)
        assert " ".join(text.split()) == " ".join(load_scenario(name).description.split())
    assert max(len(line) for line in out.splitlines()) <= 100


def test_a_step_without_progress_of_its_own_shows_its_time_until_the_callers_does(
        monkeypatch):
    import io
    import time

    from ivs_drake.progress import RunProgress, StatusLine

    monkeypatch.setenv("IVS_DRAKE_PROGRESS_EVERY_S", "0.1")
    log = io.StringIO()
    with StatusLine(log).ticking("planning"):
        time.sleep(0.05)  # shorter than the interval: nothing
    assert log.getvalue() == ""
    with StatusLine(log).ticking("planning"):
        time.sleep(0.45)
    lines = log.getvalue().splitlines()
    assert 2 <= len(lines) <= 5 and set(lines) == {"  planning: 0:00 elapsed"}, lines
    log = io.StringIO()
    progress = RunProgress(log)
    with progress.ticking("planning"):
        time.sleep(0.25)
        progress(0.0, 1.0, 5.0)  # the run's own progress: the ticking stops
        time.sleep(0.35)
        progress(0.2, 1.0, 5.0)
    lines = log.getvalue().splitlines()
    ticks = [k for k, line in enumerate(lines) if line == "  planning: 0:00 elapsed"]
    runs = [k for k, line in enumerate(lines) if line.startswith("  t =")]
    assert ticks and runs and sorted(ticks + runs) == list(range(len(lines))), lines
    assert max(ticks) < min(runs) and lines[-1].startswith("  t =   0.2 s"), lines  # none after
