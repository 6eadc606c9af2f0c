"""Reports: metrics of runs checked against the logs, figures written and not blank."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.image import imread

from ivs_drake.report import FIGURES, run_metrics, save_figures, write_metrics
from ivs_drake.report.figures import (
    figure_desired_image,
    figure_first_image,
    plot_planned_image_trajectories,
    synthetic_image,
)
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.supervisor import RUN_STATUSES

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper")


@pytest.fixture(scope="module")
def fig7(scenario):
    return run_ideal(scenario, "planned", "both")


@pytest.fixture(scope="module")
def fig6(scenario):
    return run_ideal(scenario, "planned", "visibility")


@pytest.fixture(scope="module")
def classic(scenario):
    return run_ideal(scenario, "ibvs-desired")


@pytest.fixture(scope="module")
def refused(scenario):
    # the global stage alone, with a budget of one iteration: no path, the plan is refused
    harsh = with_overrides(scenario, **{"planner.method": "global",
                                        "planner.global_stage.max_iterations": 1,
                                        "planner.global_stage.restarts": 0})
    return harsh, run_ideal(harsh, "planned", "both")


def _json_round_trip(metrics):
    text = json.dumps(metrics, allow_nan=False)
    assert json.loads(text) == metrics
    return text


def test_fig7_metrics_match_the_log(scenario, fig7):
    m = run_metrics(fig7, scenario, mode="ideal-loop", potentials="both", controller="planned")
    run, log = m["run"], fig7.log
    assert m["scenario"] == "paper" and m["statuses"] == list(RUN_STATUSES)
    assert run["status"] == "converged" and m["plan"]["status"] == "converged"
    s_end, goal = log["s"][-1], scenario.desired_image()  # ideal loop: s* = true projection
    per_mark = np.hypot(*(s_end - goal).T)
    assert run["final_error_px"] == pytest.approx(np.sqrt(np.mean(per_mark**2)), rel=1e-9)
    assert run["final_error_max_px"] == pytest.approx(per_mark.max(), rel=1e-9)
    e = log["s"] - log["s_star"]
    assert run["max_tracking_error_px"] == pytest.approx(np.hypot(e[..., 0], e[..., 1]).max())
    assert run["max_tracking_error_px"] < 5.0  # the paper's Fig. 7e bound
    assert m["plan"]["hidden_marks"] == [] and run["hidden_mark_frames"] == {}
    assert run["frames"] == len(log["t_s"]) == run["frames_all_marks_visible"]
    assert run["camera_path_length_m"] > run["straight_line_length_m"] > 0
    assert m["plan"]["min_occlusion_distance_per_pair_px"]["7:P1"] >= scenario.planner.xi_px
    assert run["sim_time_s"] == pytest.approx(log["t_s"][-1])
    assert run["max_joint_speed_rad_s"] is None and run["min_joint_limit_margin_rad"] is None
    _json_round_trip(m)


def test_fig6_plan_hides_mark_7(scenario, fig6):
    m = run_metrics(fig6, scenario, mode="ideal-loop", potentials="visibility",
                    controller="planned")
    assert m["plan"]["hidden_marks"] == [7]
    assert m["plan"]["min_occlusion_distance_per_pair_px"]["7:P1"] < 0
    assert m["run"]["status"] == "occluded"
    assert set(m["run"]["hidden_mark_frames"]) == {"7"}
    assert m["run"]["hidden_mark_frames"]["7"] >= 1
    assert m["run"]["frames_all_marks_visible"] < m["run"]["frames"]
    _json_round_trip(m)


def test_classic_ibvs_has_no_plan(scenario, classic):
    m = run_metrics(classic, scenario, mode="ideal-loop", potentials=None,
                    controller="ibvs-desired")
    assert all(value is None for value in m["plan"].values())
    assert m["run"]["status"] == "fov_exit" and m["run"]["min_border_margin_px"] < 0
    _json_round_trip(m)


def test_refused_run_gives_a_complete_dict(refused, fig7, scenario, tmp_path):
    harsh, run = refused
    m = run_metrics(run, harsh, mode="ideal-loop", potentials="both", controller="planned")
    full = run_metrics(fig7, scenario, mode="ideal-loop", potentials="both",
                       controller="planned")
    assert m["plan"]["status"] == "unreachable" and m["run"]["status"] == "unreachable"
    assert set(m["run"]) == set(full["run"]) and set(m["plan"]) == set(full["plan"])
    assert m["run"]["frames"] == 0
    for key in ("final_error_px", "max_tracking_error_px", "min_border_margin_px",
                "camera_path_length_m", "sim_time_s", "real_time_factor"):
        assert m["run"][key] is None
    path = write_metrics(m, tmp_path / "metrics.json")
    assert json.loads(path.read_text()) == json.loads(_json_round_trip(m))
    assert m["plan"]["stage"] == "global" and m["plan"]["global"]["iterations"] == 1
    assert "no safe path" in m["plan"]["message"]
    assert save_figures(run, harsh, tmp_path / "figs") == []  # no configuration, no frame


def _check_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert path.stat().st_size > 5000
    pixels = imread(path)
    assert pixels.ndim == 3 and pixels[..., :3].std() > 0.02  # not a blank canvas


def test_save_figures_fig7(scenario, fig7, tmp_path):
    written = save_figures(fig7, scenario, tmp_path, dpi=60)
    # one figure per guarded pair of the plan (the paper's: marks 5-11 behind P1)
    pairs = scenario.guarded_pair_names(fig7.task.plan.guarded_pairs)
    assert len(pairs) == 7 and (7, "P1") in pairs
    pair_files = [f"distance_mark{m}_{p}.png" for m, p in pairs]
    fixed = [f"{stem}.png" for stem in FIGURES]
    k = fixed.index("followed_image_trajectories.png") + 1
    assert [p.name for p in written] == fixed[:k] + pair_files + fixed[k:]
    for path in written:
        _check_png(path)


def _check_pdf(path, *, vector: bool):
    """A parseable PDF: header, %%EOF, startxref at the xref table, every in-use object
    where the table says, at least one page; vector: no raster image inside."""
    import re

    data = path.read_bytes()
    assert data.startswith(b"%PDF-1.") and data.rstrip().endswith(b"%%EOF")
    xref_at = int(re.findall(rb"startxref\s+(\d+)\s+%%EOF", data)[-1])
    assert data[xref_at:xref_at + 4] == b"xref"
    lines = data[xref_at:].split(b"\n")
    first, count = (int(x) for x in lines[1].split())
    offsets = [int(line[:10]) for line in lines[2:2 + count] if line[17:18] == b"n"]
    assert len(offsets) > 10
    for number, offset in enumerate(offsets, start=first + 1):
        assert re.match(rb"\d+ 0 obj", data[offset:offset + 20]), (path, offset)
    assert len(re.findall(rb"/Type /Page\b", data)) >= 1
    assert (b"/Subtype /Image" not in data) == vector
    assert path.stat().st_size > 5000


def _check_svg(path):
    """A parseable SVG document with vector paths and a size."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert root.get("width", "").endswith("pt") and root.get("height", "").endswith("pt")
    assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 50


def test_vector_figures_pdf_and_svg(scenario, fig7, tmp_path):
    only = ("combined_panels", "planned_image_trajectories", "desired_image")
    pdfs = save_figures(fig7, scenario, tmp_path, fmt="pdf", only=only)
    svgs = save_figures(fig7, scenario, tmp_path, fmt="svg", dpi=72, only=only)
    assert [p.name for p in pdfs] == [f"{stem}.pdf" for stem in only]
    assert [p.name for p in svgs] == [f"{stem}.svg" for stem in only]
    for path in pdfs:
        _check_pdf(path, vector=path.stem != "desired_image")  # the image is a raster
    for path in svgs:
        _check_svg(path)
    with pytest.raises(ValueError, match="fmt must be one of"):
        save_figures(fig7, scenario, tmp_path, fmt="jpg")
    with pytest.raises(ValueError, match="dpi must be"):
        save_figures(fig7, scenario, tmp_path, dpi=0)


def test_combined_figure_has_six_lettered_panels_and_captions(scenario, fig7):
    from ivs_drake.report.figures import figure_combined_panels

    fig = figure_combined_panels(fig7, scenario)
    letters = [ax.get_title(loc="left") for ax in fig.axes if ax.get_title(loc="left")]
    assert [t.split("$")[1] for t in letters] == [
        f"\\mathbf{{({c})}}" for c in "abcdef"]
    assert "converged at t =" in fig.get_suptitle() and "'paper'" in fig.get_suptitle()
    followed = fig.axes[1]  # (b): the plan faint beneath the followed trajectories
    faint = [line for line in followed.get_lines() if line.get_alpha() == 0.25]
    assert len(faint) == len(scenario.mark_ids())


def test_mark_numbers_do_not_overlap(scenario):
    """Marks whose starts nearly coincide get their numbers apart, inside the axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from ivs_drake.report.figures import plot_image_trajectories

    n = len(scenario.mark_ids())
    start = np.array([[300.0 + 3 * j, 200.0 + 2 * (j % 3)] for j in range(n)])  # a cluster
    uv = np.stack([start, start + [[100.0, 50.0]]])
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    plot_image_trajectories(uv, scenario, ax, title="cluster")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [Text.get_window_extent(t, renderer) for t in ax.texts]  # the text, no leader
    assert len(boxes) == n
    overlaps = sum(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    assert overlaps == 0, f"{overlaps} pairs of mark numbers overlap"


def test_classic_ibvs_skips_plan_figures(scenario, classic, tmp_path):
    names = {p.name for p in save_figures(classic, scenario, tmp_path, dpi=50)}
    assert "planned_image_trajectories.png" not in names and "combined_panels.png" not in names
    assert not any(name.startswith("distance_mark") for name in names)
    assert {"followed_image_trajectories.png", "camera_velocities.png"} <= names
    fig = figure_first_image(classic, scenario)
    assert "synthetic" in fig.axes[0].get_title()
    with pytest.raises(ValueError, match="no planned path"):
        plot_planned_image_trajectories(classic, scenario, fig.axes[0])


def test_synthetic_image_disks():
    image = synthetic_image([[100.0, 50.0], [np.nan, np.nan]], 200, 120, 5.0)
    assert image.shape == (120, 200) and image.dtype == np.uint8
    assert abs(np.count_nonzero(image) - np.pi * 25) < 10  # one disk, the NaN one skipped
    v, u = np.nonzero(image)
    assert np.mean(u + 0.5) == pytest.approx(100.0) and np.mean(v + 0.5) == pytest.approx(50.0)


@pytest.mark.slow
def test_rendered_run_images(scenario, tmp_path):
    from ivs_drake.drake.run import run_drake

    run = run_drake(scenario, mode="rendered", potentials="none")
    assert run.status == "fov_exit"
    m = run_metrics(run, scenario, mode="drake-rendered", potentials="none",
                    controller="planned")
    q, (q_min, q_max) = run.log["q"], run.joint_limits_rad
    assert m["run"]["min_joint_limit_margin_rad"] == pytest.approx(
        np.minimum(q - q_min, q_max - q).min())
    assert m["run"]["max_joint_speed_rad_s"] == pytest.approx(np.abs(run.log["qdot"]).max())
    _json_round_trip(m)  # features lost in the last frame are NaN in the log
    fig = figure_first_image(run, scenario)
    np.testing.assert_array_equal(fig.axes[0].images[0].get_array(), run.images["first"])
    assert "rendered" in fig.axes[0].get_title()
    # without --video nothing but these three frames is kept (the taught one: Fig. 5b)
    assert set(run.images) == {"desired", "first", "last"}
    desired = figure_desired_image(run, scenario).axes[0]
    np.testing.assert_array_equal(desired.images[0].get_array(), run.images["desired"])
    assert desired.get_title().startswith("Desired image s* (rendered)")
    written = save_figures(run, scenario, tmp_path, dpi=50, only=("first_image", "last_image"))
    assert [p.name for p in written] == ["first_image.png", "last_image.png"]
    for path in written:
        _check_png(path)


def test_smooth_start_and_hand_over(scenario, fig7, monkeypatch):
    """The time scaling starts and ends at rest (docs/method.md sec. 6): no velocity jump at
    the start nor where the path hands over to the final regulation; the paper's law as is
    (ramp 0) jumps at both."""
    from functools import partial

    import ivs_drake.servo.planning
    from ivs_drake.core.timing import timing_law

    T = scenario.camera.period_s
    m = run_metrics(fig7, scenario, mode="ideal-loop", potentials="both", controller="planned")
    run = m["run"]
    T_c = np.vstack([np.zeros(6), fig7.log["T_c"]])
    jumps = np.linalg.norm(np.diff(T_c, axis=0)[:, :3], axis=1)
    assert run["max_velocity_jump_m_s"] == pytest.approx(jumps.max())
    assert run["max_camera_acceleration_m_s2"] == pytest.approx(jumps.max() / T)
    w_jumps = np.degrees(np.linalg.norm(np.diff(T_c, axis=0)[:, 3:], axis=1))
    assert run["max_camera_acceleration_deg_s2"] == pytest.approx(w_jumps.max() / T)

    def end_jumps(result):
        t, end = result.log["t_s"], result.task.trajectory.duration_s
        T_c = np.vstack([np.zeros(6), result.log["T_c"]])
        v = np.linalg.norm(np.diff(T_c, axis=0)[:, :3], axis=1)
        near_end = (t > end - 1.0) & (t < end + 1.0)
        return v[0], v[near_end].max()

    start, end = end_jumps(fig7)
    assert start < 1e-3 and end < 0.01  # m/s in one period: measured 0 and 0.0058
    assert run["max_camera_acceleration_m_s2"] < 1.0  # measured 0.46 (a turn of the path)
    assert fig7.max_tracking_error_px < 5.0

    monkeypatch.setattr(ivs_drake.servo.planning, "timing_law", partial(timing_law, ramp_s=0.0))
    abrupt = run_ideal(scenario, "planned", "both")
    assert abrupt.status == "converged"
    start0, end0 = end_jumps(abrupt)
    assert start0 > 0.05 and end0 > 0.05  # measured 0.079 and 0.11 m/s in one period
    before = run_metrics(abrupt, scenario, mode="ideal-loop", potentials="both",
                         controller="planned")["run"]
    assert before["max_camera_acceleration_m_s2"] > 2 * run["max_camera_acceleration_m_s2"]
    _json_round_trip(m)
