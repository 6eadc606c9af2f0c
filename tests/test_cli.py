"""The command line, run as a user runs it (a subprocess), on good and bad input."""

import json
import subprocess
import sys

import pytest
import yaml

from ivs_drake.scenario import load_scenario


def ivs_drake(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ivs_drake", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600, check=False)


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
    files = {p.name for p in (tmp_path / "fig7").iterdir()}
    assert {"replay.html", "planned_image_trajectories.png", "tracking_error.png"} <= files


def test_failed_run_exits_3_with_its_status(tmp_path):
    out = ivs_drake("run", "--mode", "ideal", "--potentials", "none", "--out", tmp_path)
    assert out.returncode == 3, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("fov_exit")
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
    (lambda data: data["control"].pop("lambda_per_s"), "lambda_per_s"),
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
