"""summary.png and summary.md: one colour per outcome, clipping said, statistics apart."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import pytest

from ivs_drake.campaign import summary


def _rows():
    """Six hand-made rows: two planned successes (one error below the floor), a planned
    collision, and ibvs-current fov_exit, occluded and a success."""
    def row(controller, status, error, success):
        return {"controller": controller, "status": status, "final_error_px": error,
                "success": success, "max_tracking_error_px": None, "path_ratio": 1.0,
                "final_translation_error_m": 0.0, "final_rotation_error_deg": 0.0,
                "error": None}
    return [row("planned", "converged", 1e-7, True), row("planned", "converged", 0.4, True),
            row("planned", "collision", 30.0, False),
            row("ibvs-current", "fov_exit", 80.0, False),
            row("ibvs-current", "occluded", 60.0, False),
            row("ibvs-current", "converged", 0.2, True)]


def test_each_outcome_has_one_colour_in_both_panels_and_clipping_is_said(tmp_path,
                                                                         monkeypatch):
    rows = _rows()
    stats = summary.summarize(rows)
    figures = []
    monkeypatch.setattr(plt, "close", lambda fig: figures.append(fig))
    summary.save_summary_figure(stats, rows, tmp_path / "summary.png")
    ax_bar, ax_err = figures[0].axes
    bar_colour = {c.get_label(): mcolors.to_hex(c.patches[0].get_facecolor())
                  for c in ax_bar.containers}
    points = {}
    for collection in ax_err.collections:
        colour = mcolors.to_hex(collection.get_facecolor()[0])
        points.setdefault(collection.get_label(), set()).add(colour)
    for outcome in ("success", "collision", "fov_exit", "occluded"):
        assert outcome in bar_colour
        labelled = {c for label, cs in points.items() if label == outcome for c in cs}
        assert labelled == {bar_colour[outcome]}
    assert len(set(bar_colour.values())) == len(bar_colour)  # no two outcomes alike
    texts = [t.get_text() for t in ax_err.texts]
    assert any("1 errors below 0.0001 px" in text for text in texts)


def test_the_median_final_error_is_given_for_successes_and_failures_apart(monkeypatch):
    monkeypatch.setattr(summary, "breakdown_markdown", lambda figures, params: "")
    stats = summary.summarize(_rows())
    planned = stats["planned"]
    assert planned["median_final_error_success_px"] == pytest.approx(0.2)  # of 1e-7, 0.4
    assert planned["median_final_error_failure_px"] == pytest.approx(30.0)
    text = summary.summary_markdown(stats, {"scenario": "x", "trials": 3}, _rows(), figures={})
    assert "successes / failures" in text
    assert "| planned | 3 | 2 (67 %)" in text and "0.2 / 30" in text
