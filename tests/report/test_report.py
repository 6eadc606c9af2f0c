"""Reports: metrics of runs checked against the logs; figures written, not blank, drawing
the logged data, their text inside them at journal sizes, their PDF fonts TrueType."""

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
from ivs_drake.report.timeseries import run_series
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
    fixed = [f"{stem}.png" for stem in FIGURES if stem != "joint_trajectories"]  # no arm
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


def test_mark_numbers_do_not_overlap(scenario, fig7):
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
    plot_image_trajectories(uv, run_series(fig7, scenario), ax, title="cluster")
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
    m = run_metrics(run, scenario, mode="rendered", potentials="none",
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
    # the time series of a rendered run: the three frames, the marks lost in the last one
    from ivs_drake.report.timeseries import read_series, write_series

    write_series(run_series(run, scenario, mode="rendered", potentials="none"), tmp_path)
    series = read_series(tmp_path)
    for which in ("first", "last", "desired"):
        np.testing.assert_array_equal(series.arrays[f"image_{which}"], run.images[which])
    found = series.per_mark("found_M{}")
    np.testing.assert_array_equal(found, np.all(np.isfinite(run.log["s"]), axis=2))
    assert not found[-1].all() and series.columns["status"][-1] == "fov_exit"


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


# --- the figures draw the logged data, at journal sizes, with TrueType fonts -----------
@pytest.fixture(scope="module")
def drake_run(scenario):
    """A Drake run (ideal camera): it has the arm's joints."""
    from ivs_drake.drake.run import run_drake

    return run_drake(scenario, mode="ideal", controller="ibvs-mean")


def _curves(ax):
    """The data curves of an axes: its lines but the constant reference lines (axhline)."""
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 2]


def test_figures_draw_the_logged_data(scenario, fig7):
    """What is drawn, read back from the artists, is the run's log (poses recomputed with
    scipy, condition numbers with numpy's cond)."""
    from scipy.spatial.transform import Rotation

    from ivs_drake.core.interaction import interaction_matrix_pixels
    from ivs_drake.report import figures

    log, t = fig7.log, fig7.log["t_s"]
    ax = figures.figure_image_error(fig7, scenario).axes[0]
    lines = _curves(ax)
    assert len(lines) == 2 * len(scenario.mark_ids())
    for j in range(len(scenario.mark_ids())):
        for k in (0, 1):  # u solid, v dashed
            np.testing.assert_array_equal(lines[2 * j + k].get_xdata(), t)
            np.testing.assert_allclose(lines[2 * j + k].get_ydata(),
                                       log["s"][:, j, k] - fig7.s_goal[j, k], atol=1e-12)
    v, w = figures.figure_camera_velocities(fig7, scenario).axes
    for i in range(3):
        np.testing.assert_allclose(_curves(v)[i].get_ydata(), 100.0 * log["T_c"][:, i])
        np.testing.assert_allclose(_curves(w)[i].get_ydata(), np.degrees(log["T_c"][:, 3 + i]))
    p, r = figures.figure_camera_pose(fig7, scenario).axes
    X_DT = np.linalg.inv(scenario.X_TD())
    p_DC = log["p_TC"] @ X_DT[:3, :3].T + X_DT[:3, 3]
    thetau = Rotation.from_matrix(X_DT[:3, :3] @ log["R_TC"]).as_rotvec()
    for i in range(3):
        np.testing.assert_allclose(_curves(p)[i].get_ydata(), 100.0 * p_DC[:, i], atol=1e-10)
        np.testing.assert_allclose(_curves(r)[i].get_ydata(), np.degrees(thetau[:, i]),
                                   atol=1e-7)
    cond = _curves(figures.figure_condition_number(fig7, scenario).axes[0])[0].get_ydata()
    K = scenario.camera.intrinsics().K
    for k in (0, len(t) // 2, len(t) - 1):
        L = interaction_matrix_pixels(log["s"][k], log["depth_m"][k], K)
        assert cond[k] == pytest.approx(np.linalg.cond(L), rel=1e-9)
    path = figures.figure_camera_path(fig7, scenario).axes[0]
    x, y, z = path.get_lines()[0].get_data_3d()
    np.testing.assert_allclose(np.stack([x, y, z], axis=1), 100.0 * log["p_TC"])


def test_joint_figure_draws_the_joints_against_their_limits(scenario, drake_run):
    from ivs_drake.report.figures import figure_joint_trajectories

    q, (q_min, q_max) = drake_run.log["q"], drake_run.joint_limits_rad
    absolute, in_range = figure_joint_trajectories(drake_run, scenario).axes
    for i in range(6):
        np.testing.assert_array_equal(_curves(absolute)[i].get_ydata(), q[:, i])
        np.testing.assert_allclose(_curves(in_range)[i].get_ydata(),
                                   (q[:, i] - q_min[i]) / (q_max[i] - q_min[i]))
    limits = sorted({line.get_ydata()[0] for line in in_range.get_lines()
                     if line.get_linestyle() == "-" and len(line.get_xdata()) == 2})
    assert limits == [0.0, 1.0]


def _texts_outside(fig) -> list[str]:
    """The texts drawn (titles, labels, legends, annotations; tick labels through the
    figure's tight box) that leave the figure, by more than a pixel."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = [fig._suptitle] if fig._suptitle is not None else []
    for legend in fig.legends:
        texts += legend.get_texts()
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label,
                  *ax.texts, *([ax.get_legend().get_title(), *ax.get_legend().get_texts()]
                               if ax.get_legend() else [])]
    box = fig.bbox.padded(1.0)
    outside = []
    for text in texts:
        if text.get_visible() and text.get_text().strip():
            extent = text.get_window_extent(renderer)
            if not (box.contains(*extent.p0) and box.contains(*extent.p1)):
                outside.append(text.get_text()[:40])
    tight = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)
    if not (box.contains(*tight.p0) and box.contains(*tight.p1)):
        outside.append(f"the tick labels: tight box {tight.extents.round(1)}")
    return outside


@pytest.mark.parametrize("size, inches", [("column", (3.5, None)), ("page", (7.16, None)),
                                          ("5x3.5", (5.0, 3.5))])  # combined: taller
def test_no_text_leaves_the_figure_at_journal_sizes(scenario, fig7, drake_run, size, inches):
    from ivs_drake.report.figures import figure_joint_trajectories, figure_stems
    from ivs_drake.report.style import parse_figure_size

    figure_size = parse_figure_size(size)
    stems = figure_stems(run_series(fig7, scenario), size=figure_size)
    if size != "column":  # every figure at the column width, a few at the others
        stems = [(stem, make) for stem, make in stems if stem in (
            "combined_panels", "camera_path", "image_error", "planned_image_trajectories")]
    stems.append(("joint_trajectories",
                  lambda: figure_joint_trajectories(drake_run, scenario, size=figure_size)))
    for stem, make in stems:
        fig = make()
        width, height = fig.get_size_inches()
        assert width == pytest.approx(inches[0])
        if inches[1] is not None:  # the six panels are never made lower than 1.15 x 5 in
            expected = 5.0 * 15.0 / 13.0 if stem == "combined_panels" else inches[1]
            assert height == pytest.approx(expected), stem
        assert _texts_outside(fig) == [], stem


def test_pdf_fonts_are_truetype(scenario, fig7, tmp_path):
    """pdffonts (poppler-utils) lists the fonts of every PDF: TrueType (Type 42), never
    Type 3 (which journals refuse); titles, bold letters and math text included."""
    import shutil
    import subprocess

    assert shutil.which("pdffonts"), "pdffonts missing: apt-get install poppler-utils"
    only = ("combined_panels", "camera_pose", "condition_number")
    pdfs = save_figures(fig7, scenario, tmp_path, formats="pdf,png", only=only, size="column")
    assert [p.name for p in pdfs] == [f"{s}.{f}" for s in only for f in ("pdf", "png")]
    for path in pdfs[::2]:
        header, dashes, *listing = subprocess.run(
            ["pdffonts", str(path)], capture_output=True, text=True, check=True).stdout.splitlines()
        start = dashes.index(" ") + 1  # the columns: name, type, encoding, ...
        end = dashes.index(" ", start)
        assert header[start:end].strip() == "type"
        kinds = {line[start:end].strip() for line in listing}
        assert listing and kinds <= {"CID TrueType", "TrueType"}, (path.name, listing)


def test_figure_sizes_and_formats_are_checked():
    from ivs_drake.report.style import FigureSize, parse_figure_size, parse_formats

    assert parse_figure_size("column").inches((7.0, 5.6)) == (3.5, pytest.approx(2.8))
    assert parse_figure_size("PAGE").inches((7.5, 4.6))[0] == 7.16
    assert parse_figure_size("3.5x2.6").inches((13.0, 15.0)) == (3.5, 2.6)
    assert parse_figure_size(None) == FigureSize() and FigureSize().inches((7, 5)) == (7, 5)
    for bad in ("wide", "3x", "0.2x3", "3x100", "-3x2"):
        with pytest.raises(ValueError, match="--figure-size"):
            parse_figure_size(bad)
    assert parse_formats("pdf, PNG,pdf") == ("pdf", "png")
    for bad in ("jpg", ",", "png,eps"):
        with pytest.raises(ValueError, match="--format"):
            parse_formats(bad)


def test_many_marks_get_a_legend_of_their_parts(scenario, fig7):
    """22 curves (u and v of 11 marks): one colour family per part, named in the legend."""
    from matplotlib.colors import rgb_to_hsv

    from ivs_drake.report.figures import figure_image_error

    ax = figure_image_error(fig7, scenario).axes[0]
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert labels == ["P1: marks 1-4", "P2: marks 5-8", "P3: marks 9-11", "u", "v"]
    hues = [rgb_to_hsv(line.get_color()[:3])[0] for line in _curves(ax)[::2]]
    part = scenario.mark_part_index()
    for k in range(3):  # a part's marks: close hues, far from the other parts'
        mine = [h for h, p in zip(hues, part) if p == k]
        others = [h for h, p in zip(hues, part) if p != k]
        assert max(mine) - min(mine) < 0.05
        assert min(abs(a - b) for a in mine for b in others) > 0.05


def test_captions_name_the_law_the_outcome_and_the_plans_stage(scenario, fig7, drake_run):
    import dataclasses

    from ivs_drake.report.figures import run_caption

    series = run_series(fig7, scenario)
    assert run_caption(series).endswith("converged at t = 17.2 s (431 frames); plan: stage one")
    assert run_caption(series, short=True) == ("'paper', planned: converged at t = 17.2 s; "
                                               "stage one")
    plan = {**series.info["plan"], "stage": "global", "stage_one_status": "local_minimum"}
    rescued = dataclasses.replace(series, info={**series.info, "plan": plan})
    assert run_caption(rescued).endswith("; plan: global stage (stage one: local_minimum)")
    title = plot_planned_image_trajectories.__wrapped__  # the panel names the stage too
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    title(rescued, ax)
    assert "global stage (stage one: local_minimum)" in ax.get_title()
    classic = run_caption(run_series(drake_run, scenario))
    assert "classic IBVS (mean)" in classic and "plan" not in classic
