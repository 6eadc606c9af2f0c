"""The command line, run as a user runs it (a subprocess), on good and bad input."""

import copy
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ivs_drake.scenario import load_scenario

ROOT = Path(__file__).parents[2]


def ivs_drake(*args, cwd=None):
    """The command's CompletedProcess; run from ``cwd`` it still runs this tree's package
    (not an installed one)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    return subprocess.run([sys.executable, "-m", "ivs_drake", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=600,
                          check=False)


def test_scenarios_lists_the_builtin_ones():
    out = ivs_drake("scenarios")
    assert out.returncode == 0
    names = [line.split()[0] for line in out.stdout.splitlines()]
    assert {"paper", "rotation170", "large_motion"} <= set(names)


def test_run_writes_results_and_exits_0_on_success(tmp_path):
    out = ivs_drake("run", "paper", "--mode", "ideal", "--out", tmp_path / "fig7")
    assert out.returncode == 0, out.stderr
    summary = out.stdout.strip().splitlines()[-1]
    assert summary.startswith("converged") and "final error" in summary
    assert "t = " in out.stderr  # progress was shown
    metrics = json.loads((tmp_path / "fig7" / "metrics.json").read_text())
    assert metrics["run"]["status"] == "converged"
    assert metrics["plan"]["status"] == "converged" and metrics["plan"]["hidden_marks"] == []
    assert metrics["potentials"] == "both" and metrics["controller"] == "planned"
    assert metrics["occlusion_truth"] == "ray_cast"
    files = {p.name for p in (tmp_path / "fig7").iterdir()}
    assert {"replay.html", "planned_image_trajectories.png", "tracking_error.png"} <= files


def _readme_run_command() -> list[str]:
    """The arguments of the README's first ``ivs-drake run`` command (the default run)."""
    readme = (Path(__file__).parents[2] / "README.md").read_text()
    line = next(line for line in readme.splitlines() if "ivs-drake run " in line)
    return line.split("ivs-drake ", 1)[1].split("`")[0].split()


@pytest.mark.slow
def test_the_readmes_default_run_prints_no_warning_and_no_server(tmp_path):
    """Nothing is wrong with the paper's run: no warning, and no line about a Meshcat server
    nobody asked for (one still records replay.html)."""
    args = _readme_run_command()
    assert args[:2] == ["run", "paper"] and "--out" in args
    args[args.index("--out") + 1] = str(tmp_path / "fig7")
    out = ivs_drake(*args)
    assert out.returncode == 0, out.stderr
    assert "warning:" not in out.stderr and "Meshcat" not in out.stderr, out.stderr
    assert "d* range:" not in out.stderr
    assert (tmp_path / "fig7" / "replay.html").stat().st_size > 1_000_000


def test_d_star_findings_go_to_metrics_and_to_verbose_only(tmp_path):
    """The paper's plan is followable at the d* estimate but not at x2 of it: a finding of
    the d* range, in metrics.json always, on stderr with --verbose only."""
    quiet = ivs_drake("run", "paper", "--mode", "ideal", "--out", tmp_path / "quiet")
    verbose = ivs_drake("run", "paper", "--mode", "ideal", "--verbose", "--out",
                        tmp_path / "verbose")
    assert quiet.returncode == verbose.returncode == 0, quiet.stderr + verbose.stderr
    warnings = json.loads((tmp_path / "quiet" / "metrics.json").read_text())["plan"]["warnings"]
    assert any(w.startswith("the arm could not follow the plan were d* x2 the estimate")
               for w in warnings), warnings
    for out in (quiet, verbose):
        assert "warning:" not in out.stderr and "Meshcat" not in out.stderr, out.stderr
    assert "d* range:" not in quiet.stderr
    lines = [line for line in verbose.stderr.splitlines() if line.startswith("d* range: ")]
    assert [line.removeprefix("d* range: ") for line in lines] == warnings


def test_failed_run_exits_3_with_its_status(tmp_path):
    out = ivs_drake("run", "--mode", "ideal", "--potentials", "none", "--out", tmp_path)
    assert out.returncode == 3, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("fov_exit")
    # The attraction-only plan leaves the image: it is run as asked, with a warning.
    assert "warning: the path fails a constraint that potentials 'none' do not enforce: " \
           "border: mark" in out.stderr
    assert json.loads((tmp_path / "metrics.json").read_text())["run"]["status"] == "fov_exit"


def _scenario_file(tmp_path, edit):
    data = load_scenario("paper").to_dict()
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _set(path, value):
    def edit(data):
        *parents, last = path.split(".")
        node = data
        for key in parents:
            node = node[int(key)] if key.isdigit() else node[key]
        node[last] = value
    return edit


@pytest.mark.parametrize("edit, field", [
    (_set("camera.fx_px", 0.0), "camera.fx_px"),
    (_set("planner.alpha_px", 400.0), "planner.alpha_px"),
    (_set("poses.X_TD.thetau_rad", [0.0, 3.14159, 0.0]), "poses.X_TD"),
    (_set("planner.gamma", "large"), "planner.gamma"),
    (_set("planner.colour", "blue"), "colour"),
    (lambda data: data.pop("d_star_estimate_m"), "d_star_estimate_m"),
    # accepted before, then a traceback
    (_set("noise_seed", -1), "noise_seed"),
    (_set("truth.focal_scale", 1e300), "truth.focal_scale"),
    (_set("camera.width_px", 10**6), "camera.width_px"),
    (_set("control.converged_error_px", 1e9), "control.converged_error_px"),
    (_set("camera.period_s", 1e6), "camera.period_s"),
    (_set("truth.mount_offset_m", [1e300, 0.0, 0.0]), "truth.mount_offset_m"),
    (_set("robot.damping", 1e300), "robot.damping"),
])
def test_bad_scenario_exits_2_with_one_line_naming_file_and_field(tmp_path, edit, field):
    path = _scenario_file(tmp_path, edit)
    out = ivs_drake("run", path, "--mode", "ideal", "--out", tmp_path / "out")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert "bad.yaml" in lines[0] and field in lines[0]


def test_unparsable_yaml_and_missing_file_exit_2(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("camera: [unclosed\n")
    for target, words in ((broken, "invalid YAML"), (tmp_path / "missing.yaml", "cannot read")):
        out = ivs_drake("run", target, "--mode", "ideal")
        assert out.returncode == 2
        assert len(out.stderr.strip().splitlines()) == 1 and words in out.stderr


def test_bad_usage_exits_2():
    for args in (("run", "--mode", "dreamt"), ("fly",), ("run", "--controller", "magic")):
        out = ivs_drake(*args)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    for flag in ("--video", "--label-image", "--renderer=gl"):  # an ideal run renders none
        out = ivs_drake("run", "--mode", "ideal", flag)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
        assert f"{flag.split('=')[0]} needs --mode rendered" in out.stderr


def test_gl_renderer_without_an_x_display_exits_2(monkeypatch, tmp_path):
    """--renderer gl needs an X display: with DISPLAY unset, or naming no X server, one
    line saying so, before anything runs (no results folder)."""
    monkeypatch.delenv("DISPLAY", raising=False)
    for command in (("run", "--out", tmp_path / "run"),
                    ("preview", "--out", tmp_path / "preview"),
                    ("campaign", "--mode", "rendered", "--trials", "1", "--out",
                     tmp_path / "campaign")):
        out = ivs_drake(*command, "--renderer", "gl")
        assert out.returncode == 2, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
        assert "renderer 'gl' needs an X display" in out.stderr and "DISPLAY" in out.stderr
        assert not (tmp_path / command[-1]).exists()
    monkeypatch.setenv("DISPLAY", ":31999")  # no X server there
    out = ivs_drake("run", "--out", tmp_path / "run", "--renderer", "gl")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert "renderer 'gl' could not start" in out.stderr and ":31999" in out.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("write, words", [
    (lambda p: p.write_bytes(b"\0" * (50 * 2**20)), "the file is 50.0 MB"),
    (lambda p: p.write_text('a: &a ["lol", "lol"]\nb: &b [*a, *a]\nname: *b\n'),
     "YAML anchors (&name) are not supported"),
    (lambda p: p.write_text("name: " + "[" * 20000 + "]" * 20000 + "\n"), "nested deeper than 32"),
    (lambda p: p.write_text("name: a\nname: b\n"), "duplicate key 'name'"),
    (lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"), "a binary file"),
])
def test_hostile_scenario_files_exit_2_with_one_line(tmp_path, write, words):
    path = tmp_path / "hostile.yaml"
    write(path)
    out = ivs_drake("run", path, "--mode", "ideal", "--out", tmp_path / "out")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert "hostile.yaml" in lines[0] and words in lines[0]


def test_no_command_prints_the_usage_and_exits_2():
    out = ivs_drake()
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.startswith("usage: ivs-drake") and "a command is required" in out.stderr


@pytest.mark.parametrize("args, words", [
    (("--trials", "1000000000"), "--trials must be in [1, 100000], got 1000000000"),
    (("--trials", "0"), "--trials must be in [1, 100000], got 0"),
    (("--scheduler-timeout-s", "nan"), "--scheduler-timeout-s must be finite and > 0, got nan"),
    (("--scheduler-timeout-s", "-1"), "--scheduler-timeout-s must be finite and > 0, got -1.0"),
    (("--scheduler-timeout-s", "inf"), "--scheduler-timeout-s must be finite and > 0, got inf"),
    (("--scheduler-timeout-s", "0"), "--scheduler-timeout-s must be finite and > 0"),
    (("--seed", "-1"), "--seed must be >= 0"),
    (("--workers", "0"), "--workers must be in [1, 256], got 0"),
    (("--workers", "100000"), "--workers must be in [1, 256], got 100000"),
    (("--max-attempts", "1000000000000"), "--max-attempts must be <= 100000"),
    (("--radius-m", "1e300"), "--radius-m must be <= 10 m"),
    (("--radius-m", "nan"), "radius_m must be finite"),
    (("--tilt-deg", "90"), "tilt_deg must be finite, >= 0.0 and < 90"),
    (("--roll-deg", "-1"), "roll_deg must be finite, >= 0.0"),
    (("--max-attempts", "0"), "max_attempts must be an int >= 1"),
    (("--trials", "many"), "argument --trials: invalid int value: 'many'"),
    (("--controllers", "magic"), "magic"),
    (("--sweep", "gravity"), "gravity"),
])
def test_bad_campaign_arguments_exit_2_with_one_line(tmp_path, args, words):
    out = ivs_drake("campaign", *args, "--out", tmp_path / "campaign")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr and words in lines[0], lines
    assert not (tmp_path / "campaign").exists() or not any((tmp_path / "campaign").iterdir())


def test_folder_name_keeps_the_results_under_out():
    from ivs_drake.cli import folder_name

    assert folder_name("paper") == "paper"
    assert folder_name("/etc/cron.d/x") == "_etc_cron.d_x"
    assert folder_name("../../escape") == "_.._escape"
    assert folder_name("..") == folder_name("") == folder_name("-") == "scenario"
    assert folder_name("caf\u00e9 n\u00b01\n") == "caf__n_1_"
    assert len(folder_name("x" * 10000)) == 64


@pytest.mark.parametrize("name", ["/tmp/ivs-drake-escape", "../../ivs-drake-escape"])
def test_a_scenario_name_cannot_write_outside_out(tmp_path, name):
    data = load_scenario("paper").to_dict()
    data["name"] = name
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    (work / "evil.yaml").write_text(yaml.safe_dump(data))
    out = ivs_drake("run", "evil.yaml", "--mode", "ideal", "--potentials", "none", cwd=work)
    assert out.returncode == 3, out.stderr  # the Fig. 5 run: fov_exit
    written = [p.relative_to(tmp_path) for p in tmp_path.rglob("metrics.json")]
    folder = "_tmp_ivs-drake-escape" if name.startswith("/") else "_.._ivs-drake-escape"
    assert written == [Path(f"a/b/out/{folder}-ideal-none-planned/metrics.json")]
    assert not Path("/tmp/ivs-drake-escape-ideal-none-planned").exists()


def _run_and_interrupt(args, when, timeout_s=300, env=None):
    """Start `ivs-drake *args` (with the environment variables ``env`` added), send a real
    SIGINT once when(stderr_line) is true; return (exit code, stderr)."""
    process = subprocess.Popen([sys.executable, "-m", "ivs_drake", *map(str, args)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, **(env or {})})
    seen = []
    try:
        for line in process.stderr:
            seen.append(line)
            if when(line):
                process.send_signal(signal.SIGINT)
                break
        seen.append(process.stderr.read())
        process.wait(timeout=timeout_s)
    finally:
        if process.poll() is None:
            process.kill()
    return process.returncode, "".join(seen)


def test_ctrl_c_during_a_run_exits_130_and_keeps_the_earlier_results(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    earlier = '{"run": {"status": "converged"}}'
    (out / "metrics.json").write_text(earlier)  # an older run's
    code, stderr = _run_and_interrupt(("run", "paper", "--mode", "ideal", "--out", out),
                                      lambda line: line.startswith("  t ="))
    assert code == 130, stderr
    assert stderr.strip().splitlines()[-1] == (
        f"ivs-drake: interrupted by SIGINT; its partial output was removed and {out} is as "
        "it was")
    assert "Traceback" not in stderr
    assert [p.name for p in out.iterdir()] == ["metrics.json"]
    assert (out / "metrics.json").read_text() == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.lock", "run"]


def test_ctrl_c_while_the_figures_are_written_leaves_no_results(tmp_path):
    """metrics.json was written first: Ctrl-C then left one saying converged, no replay."""
    out = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "ivs_drake", "run", "paper", "--mode",
                                "ideal", "--out", str(out)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not list(tmp_path.glob(".run.partial-*/*.png")) and process.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        process.send_signal(signal.SIGINT)
        stderr = process.communicate(timeout=300)[1]
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert not out.exists() and not list(tmp_path.glob(".run.partial-*"))


def test_meshcat_closed_with_ctrl_c_after_a_converged_run_exits_0(tmp_path):
    code, stderr = _run_and_interrupt(
        ("run", "paper", "--mode", "ideal", "--meshcat", "--out", tmp_path / "run"),
        lambda line: line.startswith("Meshcat stays open"))
    assert code == 0, stderr
    assert "Traceback" not in stderr and stderr.strip().endswith("Meshcat closed.")
    urls = [line for line in stderr.splitlines() if "http://localhost:" in line]
    assert len(urls) == 1 and urls[0].startswith("Meshcat: http://localhost:"), stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["run"]["status"] == "converged" and (tmp_path / "run" / "replay.html").exists()


def test_a_seven_line_planar_scenario_runs_a_campaign(tmp_path):
    """docs/examples/planar_grid.yaml (a preset, look-at poses, no robot section): the
    command line places the arm's base, draws the trials and the planned law succeeds in
    each, its reconstruction chosen by the arm or by the images."""
    import csv

    example = Path(__file__).parents[2] / "docs" / "examples" / "planar_grid.yaml"
    out = ivs_drake("campaign", example, "--trials", "2", "--controllers", "planned",
                    "--mode", "ideal", "--workers", "1", "--out", tmp_path / "c")
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader((tmp_path / "c" / "trials.csv").open()))
    assert len(rows) == 2 and all(row["success"] == "True" for row in rows), rows
    assert {row["reconstruction_chosen_by"] for row in rows} <= {"arm", "images", "unique"}
    campaign = json.loads((tmp_path / "c" / "campaign.json").read_text())
    assert campaign["scenario_data"]["robot"]["X_WBase"] is not None  # placed


def test_a_signal_landing_in_a_destructor_still_interrupts(capfd):
    """Python ignores (and prints) an exception raised in a destructor or a weakref
    callback: a SIGTERM whose handler runs there is delivered again, never lost."""
    import os
    import signal

    from ivs_drake.interrupts import Interrupted, signals_interrupt

    class Dying:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):  # the handler runs here, inside the destructor
                pass

    raised = 0
    for _ in range(20):
        try:
            with signals_interrupt():
                Dying()
                for _ in range(200):
                    time.sleep(0.001)
        except Interrupted as interrupt:
            raised += interrupt.signum == signal.SIGTERM
    assert raised == 20
    assert "Exception ignored" not in capfd.readouterr().err


# --- the time series, plot and compare -------------------------------------------------
@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two runs of ivs-drake run (ideal mode): the planned law, its figures as PNG and PDF
    at the column width, and classic IBVS with the defaults."""
    root = tmp_path_factory.mktemp("runs")
    planned = ivs_drake("run", "paper", "--mode", "ideal", "--format", "png,pdf",
                        "--figure-size", "column", "--out", root / "fig7")
    assert planned.returncode == 0, planned.stderr
    classic = ivs_drake("run", "paper", "--mode", "ideal", "--controller", "ibvs-mean",
                        "--out", root / "mean")
    assert classic.returncode in (0, 3), classic.stderr
    return root / "fig7", root / "mean"


def _csv_columns(path):
    import csv

    with open(path, newline="") as stream:
        header, *rows = list(csv.reader(stream))
    return {name: [row[k] for row in rows] for k, name in enumerate(header)}


def test_run_writes_its_time_series(two_runs):
    run = two_runs[0]
    metrics = json.loads((run / "metrics.json").read_text())["run"]
    columns = _csv_columns(run / "timeseries.csv")
    assert len(columns["t_s"]) == metrics["frames"] > 100
    assert columns["status"][-1] == metrics["status"] == "converged"
    assert float(columns["t_s"][-1]) == metrics["sim_time_s"]
    assert float(columns["error_rms_px"][-1]) == pytest.approx(metrics["final_error_px"])
    assert max(float(x) for name, values in columns.items()
               if name.startswith("tracking_error_px_M") for x in values) == pytest.approx(
        metrics["max_tracking_error_px"])
    assert {"q1_rad", "x_WC_m", "u_star_px_M7", "vx_mps"} <= set(columns)
    assert (run / "timeseries.npz").is_file() and (run / "run_data.npz").is_file()


def test_plot_redraws_the_runs_figures_byte_for_byte(two_runs, tmp_path):
    """ivs-drake plot draws from the time series what the run drew: the same files, PNG
    and PDF, bit for bit; into the run folder itself by default, in another format."""
    run = two_runs[0]
    figures = sorted(p.name for p in run.iterdir() if p.suffix in (".png", ".pdf"))
    assert len(figures) == 2 * 20 and "condition_number.pdf" in figures
    out = ivs_drake("plot", run, "--out", tmp_path / "again", "--format", "png,pdf",
                    "--figure-size", "column")
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == figures
    for name in figures:
        assert (tmp_path / "again" / name).read_bytes() == (run / name).read_bytes(), name
    copy = tmp_path / "copy"
    shutil.copytree(two_runs[1], copy)
    out = ivs_drake("plot", copy, "--format", "svg")
    assert out.returncode == 0, out.stderr
    svgs = {p.stem for p in copy.glob("*.svg")}
    assert svgs == {p.stem for p in copy.glob("*.png")} and "camera_velocities" in svgs


def test_compare_overlays_the_runs(two_runs, tmp_path):
    from matplotlib.figure import Figure

    from ivs_drake.report.compare import compare_runs, draw_image_error, run_labels
    from ivs_drake.report.timeseries import read_run_folder

    out = ivs_drake("compare", *two_runs, "--out", tmp_path / "cmp", "--format", "pdf,png")
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in (tmp_path / "cmp").iterdir()) == sorted(
        f"compare_{kind}.{ext}" for kind in ("image_error", "camera_path", "velocities")
        for ext in ("pdf", "png"))
    assert len(compare_runs(two_runs, tmp_path / "cmp2", size="column")) == 3
    series = [read_run_folder(run) for run in two_runs]
    fig = Figure()
    draw_image_error(fig, series, run_labels(two_runs, series))
    lines = fig.axes[0].get_lines()
    assert [line.get_label() for line in lines] == ["fig7 (planned)", "mean (ibvs-mean)"]
    for line, run in zip(lines, two_runs):  # each run's error, as its CSV has it
        columns = _csv_columns(run / "timeseries.csv")
        assert list(line.get_xdata()) == [float(x) for x in columns["t_s"]]
        assert list(line.get_ydata()) == [float(x) for x in columns["error_rms_px"]]


def test_plot_and_compare_refuse_what_is_not_a_run_with_one_line(two_runs, tmp_path):
    no_series = tmp_path / "old"
    shutil.copytree(two_runs[0], no_series)
    (no_series / "timeseries.npz").unlink()
    for args, words in (
            (("plot", tmp_path / "missing"), "missing: not a folder"),
            (("plot", tmp_path), "no metrics.json"),
            (("compare", two_runs[0], no_series, "--out", tmp_path / "c"), "no timeseries.npz"),
            (("plot", two_runs[0], "--out", tmp_path / "p", "--figure-size", "huge"),
             "--figure-size must be"),
            (("plot", two_runs[0], "--out", tmp_path / "p", "--format", "png,gif"),
             "'gif' is not one of"),
            (("run", "--mode", "ideal", "--figure-size", "0x1"), "--figure-size"),
            (("compare",), "RUN_DIR")):
        out = ivs_drake(*args)
        assert out.returncode == 2, (args, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and words in out.stderr, out.stderr
    assert not (tmp_path / "c").exists() and not (tmp_path / "p").exists()


# --- a control law from outside the package ---------------------------------------------
GENTLE_LAW = '''"""Classic IBVS at half the scenario's gain, L at the current features."""
import numpy as np

from ivs_drake.core.interaction import interaction_matrix_pixels
from ivs_drake.core.laws import register_law


class GentleIbvs:
    def __init__(self, params):
        self.params = params

    def twist(self, s, reference, Z=None, X_DC_prior=None):
        L = interaction_matrix_pixels(s, Z, self.params.K)
        error = (s - self.params.s_goal).ravel()
        return -0.5 * self.params.lambda_per_s * np.linalg.pinv(L) @ error


register_law("gentle-ibvs", GentleIbvs, uses_depths=True, caption="gentle IBVS")
'''


def _pixel_interaction(uv, Z, K):
    """L_p (2n, 6) of eq. 20, written out here: the pixel rows of each point."""
    x = (uv[:, 0] - K[0, 2]) / K[0, 0]
    y = (uv[:, 1] - K[1, 2]) / K[1, 1]
    rows = []
    for xj, yj, Zj in zip(x, y, Z):
        rows.append(K[0, 0] * np.array([-1 / Zj, 0, xj / Zj, xj * yj, -(1 + xj**2), yj]))
        rows.append(K[1, 1] * np.array([0, -1 / Zj, yj / Zj, 1 + yj**2, -xj * yj, -xj]))
    return np.array(rows)


def test_a_law_registered_outside_the_package_runs(tmp_path):
    """A plugin file registers a law; the scenario names it (control.law) or --controller
    does; the twists the run logged are the law's formula, recomputed here."""
    plugin = tmp_path / "gentle.py"
    plugin.write_text(GENTLE_LAW)
    data = yaml.safe_load(load_scenario("paper").to_yaml())
    data["control"]["law"] = "gentle-ibvs"
    data["name"] = "gentle"
    scenario_file = tmp_path / "gentle.yaml"
    scenario_file.write_text(yaml.safe_dump(data, sort_keys=False))
    out = ivs_drake("run", scenario_file, "--mode", "ideal", "--plugin", plugin,
                    "--out", tmp_path / "run")
    assert out.returncode in (0, 3), out.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["controller"] == "gentle-ibvs" and metrics["plan"]["status"] is None
    assert metrics["run"]["frames"] > 5
    columns = _csv_columns(tmp_path / "run" / "timeseries.csv")
    ids, K = load_scenario("paper").mark_ids(), load_scenario("paper").camera.intrinsics().K
    goal = np.load(tmp_path / "run" / "run_data.npz")["s_goal_px"]
    gain = 0.5 * load_scenario("paper").control.lambda_per_s
    twist = ("vx_mps", "vy_mps", "vz_mps", "wx_radps", "wy_radps", "wz_radps")
    for k in (0, 1, 5):
        s = np.array([[float(columns[f"{c}_px_M{i}"][k]) for c in "uv"] for i in ids])
        Z = np.array([float(columns[f"Z_m_M{i}"][k]) for i in ids])
        expected = -gain * np.linalg.pinv(_pixel_interaction(s, Z, K)) @ (s - goal).ravel()
        logged = np.array([float(columns[name][k]) for name in twist])
        np.testing.assert_allclose(logged, expected, rtol=1e-6, atol=1e-9)
    assert np.linalg.norm(expected) > 1e-3  # a moving camera: the twist is not zero
    by_flag = ivs_drake("run", "paper", "--mode", "ideal", "--plugin", plugin,
                        "--controller", "gentle-ibvs", "--out", tmp_path / "flag")
    assert by_flag.returncode in (0, 3), by_flag.stderr
    assert json.loads((tmp_path / "flag" / "metrics.json").read_text())["controller"] == \
        "gentle-ibvs"


def test_unknown_laws_and_bad_plugins_exit_2_with_one_line(tmp_path):
    scenario_file = tmp_path / "gentle.yaml"
    data = yaml.safe_load(load_scenario("paper").to_yaml())
    data["control"]["law"] = "gentle-ibvs"
    scenario_file.write_text(yaml.safe_dump(data))
    broken = tmp_path / "broken.py"
    broken.write_text("import no_such_module\n")
    for args, words in (
            ((scenario_file,), "control.law: must be one of 'planned'"),
            (("paper", "--plugin", tmp_path / "missing.py"), "missing.py: no such plugin file"),
            (("paper", "--plugin", broken), "ModuleNotFoundError"),
            (("paper", "--controller", "gentle-ibvs"), "--controller must be one of")):
        out = ivs_drake("run", *args, "--mode", "ideal", "--out", tmp_path / "out")
        assert out.returncode == 2, (args, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and words in out.stderr, out.stderr


def test_a_named_pipe_as_the_scenario_exits_2_at_once(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    try:
        out = subprocess.run([sys.executable, "-m", "ivs_drake", "run", str(fifo)],
                             capture_output=True, text=True, timeout=60, check=False)
    except subprocess.TimeoutExpired:
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("ivs-drake blocked on a named pipe")
    assert out.returncode == 2
    assert out.stderr == (f"ivs-drake: error: {fifo}: not a regular file (a named pipe): a "
                          "scenario is read from a file only\n")


def test_a_file_named_like_a_builtin_scenario_is_read_and_said(tmp_path):
    data = load_scenario("paper").to_dict()
    data["name"] = "mine"
    (tmp_path / "paper").write_text(yaml.safe_dump(data))
    out = ivs_drake("run", "paper", "--mode", "ideal", "--dpi", "0", cwd=tmp_path)
    assert out.returncode == 2
    note = ("ivs-drake: paper: read the file ./paper, not the built-in scenario paper (a file "
            "of that name is here)")
    assert out.stderr.splitlines() == [note, "ivs-drake: error: --dpi must be in [1, 1200], got 0"]


@pytest.mark.parametrize("args", [("run", "--mode", "ideal"), ("preview",),
                                  ("campaign", "--trials", "1")])
def test_an_empty_out_is_refused(tmp_path, args):
    out = ivs_drake(*args, "--out", "", cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr == ("ivs-drake: error: argument --out: an empty folder name, got '': "
                          "give a folder, or leave --out out for the default\n")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("command", ["run", "preview"])
def test_a_skewed_camera_is_refused_for_a_rendered_run(tmp_path, command):
    path = _scenario_file(tmp_path, _set("camera.skew_px", 1.5))
    out = ivs_drake(command, path, "--out", tmp_path / "out")
    assert out.returncode == 2
    assert out.stderr == ("ivs-drake: error: paper: camera.skew_px: must be 0 for a rendered "
                          "run (Drake's cameras have no skew; --mode ideal takes it), got "
                          "1.5\n")
    assert not (tmp_path / "out").exists()


def test_control_characters_in_a_path_are_escaped_in_the_message(tmp_path):
    name = tmp_path / "a\x1b[2J\nb.yaml"
    out = ivs_drake("run", name, "--mode", "ideal")
    assert out.returncode == 2 and "\x1b" not in out.stderr
    assert out.stderr == (f"ivs-drake: error: {tmp_path}/a\\x1b[2J\\nb.yaml: cannot read the "
                          "file (No such file or directory)\n")


@pytest.mark.parametrize("command", ["preview", "run"])
def test_a_long_global_stage_shows_progress_and_stops_on_ctrl_c(tmp_path, command):
    """An unreachable goal (the search's thresholds tightened by 30 px) and the largest
    budget: the search would run for many minutes."""
    path = _scenario_file(tmp_path, lambda data: data["planner"].update(
        method="global", global_stage={"buffer_px": 30.0, "max_iterations": 100_000,
                                       "restarts": 100, "goal_bias": 0.0}))
    out = tmp_path / "out"
    start = time.monotonic()
    code, stderr = _run_and_interrupt(
        (command, path, "--out", out) + (("--mode", "ideal") if command == "run" else ()),
        lambda line: " elapsed" in line and not line.startswith("  0:00"), timeout_s=30,
        env={"IVS_DRAKE_PROGRESS_EVERY_S": "0.5"})
    assert code == 130, stderr
    label = "preview (the images, the plan and its checks)" if command == "preview" else \
        "before the first frame (the plan and its checks)"
    assert f"  {label}: 0:01 elapsed" in stderr.splitlines(), stderr
    assert stderr.strip().splitlines()[-1] == (
        f"ivs-drake: interrupted by SIGINT; its partial output was removed and {out} is as "
        "it was")
    assert time.monotonic() - start < 30 and "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "bad.yaml"]


def test_the_scenarios_run_section_makes_the_run_and_an_option_overrides_it(tmp_path):
    """A file's run.mode and control.law make the run (the folder's name, metrics.json's
    labels, what needs a rendered run); --mode and --controller override them."""
    def at_goal_ideal(data):
        data["poses"]["X_TC_initial"] = copy.deepcopy(data["poses"]["X_TD"])  # no YAML anchor
        data["run"] = {"mode": "ideal"}
        data["control"]["law"] = "ibvs-current"

    path = _scenario_file(tmp_path, at_goal_ideal)
    out = ivs_drake("run", path, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    metrics = json.loads((tmp_path / "out" / "paper-ideal-ibvs-current" / "metrics.json")
                         .read_text())
    assert (metrics["mode"], metrics["controller"], metrics["potentials"]) == \
        ("ideal", "ibvs-current", None)
    refused = ivs_drake("run", path, "--video", cwd=tmp_path)
    assert refused.returncode == 2 and "--video needs --mode rendered" in refused.stderr
    out = ivs_drake("run", path, "--mode", "ideal", "--controller", "ibvs-mean", "--out",
                    tmp_path / "mean")
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "mean" / "metrics.json").read_text())["controller"] == \
        "ibvs-mean"
