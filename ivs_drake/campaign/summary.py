"""The outputs of a campaign: trials.csv, summary.md, summary.png, campaign.json (and
sweeps.png with sweeps).

Per controller (:func:`summarize`): trials run, successes and success rate (success as
defined in :mod:`.rows`) with its 95 % Wilson interval (:mod:`.intervals`), median and worst final error (px RMS), median largest tracking
error (px; planned law only), median and worst final camera position error (m; mm in
summary.md) and rotation error (deg) against the true desired pose, median path ratio (camera path length / straight line), and the failures
counted by status ("error" for a crashed trial; a run that converged but hid a mark, lost
sight of one or touched a joint limit counts under "converged"). Medians and worst values
ignore rows where the quantity does not exist (e.g. no frame). With sweeps (rows with a
``sweep``), these figures pool every level, and :func:`summarize_sweeps` gives per sweep
the success rate per level per controller (summary.md: one table per sweep; sweeps.png:
one panel per sweep). summary.md then tells how the poses were sampled (refusals by reason,
|roll| per bin against the uniform draw), the success by difficulty bin and the stages of
the plans (:mod:`.breakdown`), and ends with a glossary of its figures and of the
columns of trials.csv (:mod:`.glossary`).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections import Counter
from pathlib import Path

import numpy as np

from .breakdown import breakdown, breakdown_markdown
from .columns import COLUMNS
from .glossary import glossary_markdown
from .intervals import interval_text, wilson_interval
from .sampling import ROLL_BIN_DEG


def summarize(rows: list[dict]) -> dict[str, dict]:
    """Per controller (in the rows' order), the figures of the module docstring."""
    out = {}
    for controller in dict.fromkeys(row["controller"] for row in rows):
        mine = [row for row in rows if row["controller"] == controller]
        successes = sum(bool(row["success"]) for row in mine)
        final = _values(mine, "final_error_px")
        out[controller] = {
            "trials": len(mine),
            "successes": successes,
            "success_rate": successes / len(mine),
            "success_interval_95": list(wilson_interval(successes, len(mine))),
            "median_final_error_px": _median(final),
            "worst_final_error_px": max(final) if final else None,
            "median_final_error_success_px": _median(_values(
                [row for row in mine if row["success"]], "final_error_px")),
            "median_final_error_failure_px": _median(_values(
                [row for row in mine if not row["success"]], "final_error_px")),
            "median_max_tracking_error_px": _median(_values(mine, "max_tracking_error_px")),
            **_pose_figures(mine),
            "median_path_ratio": _median(_values(mine, "path_ratio")),
            "failures_by_status": dict(sorted(Counter(
                row["status"] for row in mine if not row["success"]).items())),
        }
    return out


def _pose_figures(rows) -> dict:
    """Median and worst final camera pose errors of the rows (m, deg; None without)."""
    out = {}
    for key in ("final_translation_error_m", "final_rotation_error_deg"):
        values = _values(rows, key)
        out[f"median_{key}"] = _median(values)
        out[f"worst_{key}"] = max(values) if values else None
    return out


def write_outputs(rows: list[dict], params: dict, out_dir) -> dict[str, Path]:
    """Write the four files into out_dir (created) and return their paths by name."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stats, sweeps = summarize(rows), summarize_sweeps(rows)
    names = ["trials.csv", "summary.md", "summary.png", "campaign.json"]
    paths = {name: out_dir / name for name in names + (["sweeps.png"] if sweeps else [])}
    write_csv(rows, paths["trials.csv"])
    figures = breakdown(rows, params)
    paths["summary.md"].write_text(summary_markdown(stats, params, rows, figures)
                                   + sweeps_markdown(sweeps) + glossary_markdown())
    save_summary_figure(stats, rows, paths["summary.png"])
    if sweeps:
        save_sweeps_figure(sweeps, paths["sweeps.png"])
    redraws = {row["trial"]: row["redraws"] or 0 for row in rows}  # one pose per trial
    record = {**params, "redraws": sum(redraws.values()), "summary": stats,
              "breakdown": figures}
    if sweeps:
        record["sweep_summary"] = sweeps
    paths["campaign.json"].write_text(campaign_json(record))
    return paths


def campaign_json(record: dict) -> str:
    """The text of campaign.json: ``record`` made JSON-safe (numpy scalars to Python
    numbers, NaN and inf to null), indented, its keys sorted."""
    return json.dumps(_plain(record), indent=2, sort_keys=True) + "\n"


def campaign_params(scenario, *, source: str, trials: int, seed: int, mode: str,
                    controllers, ranges, workers, scheduler, levels=None) -> dict:
    """What campaign.json records to reproduce a campaign (the scenario in full too; the
    sweep levels and their overrides when ``levels`` is given)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        package_version = version("ivs_drake")
    except PackageNotFoundError:
        package_version = None
    return {"scenario": scenario.name, "scenario_source": str(source), "trials": trials,
            "seed": seed, "mode": mode, "controllers": list(controllers),
            "potentials": scenario.planner.potentials, "ranges": ranges.to_dict(),
            "workers": workers, "scheduler": scheduler, "package_version": package_version,
            "numpy_version": np.__version__, "scenario_data": scenario.to_dict(),
            **({"sweeps": [level.to_dict() for level in levels]} if levels else {})}


def summarize_sweeps(rows: list[dict]) -> dict[str, dict]:
    """{sweep: {level: {controller: {trials, successes, success_rate, failures,
    dominant_failure}}}}, in the rows' order; empty without sweeps. failures: {status:
    count} of the failed rows; dominant_failure: the most frequent one (None: no failure)."""
    out: dict[str, dict] = {}
    for row in rows:
        if row.get("sweep") is None:
            continue
        cell = out.setdefault(row["sweep"], {}).setdefault(row["level"], {}).setdefault(
            row["controller"], {"trials": 0, "successes": 0, "failures": {}})
        cell["trials"] += 1
        cell["successes"] += bool(row["success"])
        if not row["success"]:
            status = row.get("status") or "error"
            cell["failures"][status] = cell["failures"].get(status, 0) + 1
    for levels in out.values():
        for cells in levels.values():
            for cell in cells.values():
                cell["success_rate"] = cell["successes"] / cell["trials"]
                failures = cell["failures"]
                cell["dominant_failure"] = max(failures, key=failures.get) if failures else None
    return out


def sweeps_markdown(sweeps: dict) -> str:
    """Per sweep, a table: one line per level, successes (rate) per controller and the
    dominant failure status with its count (e.g. "18/20 (90 %), unreachable x2")."""
    lines = []
    for sweep, levels in sweeps.items():
        controllers = list(dict.fromkeys(c for cells in levels.values() for c in cells))
        lines += ["", f"## Sweep: {sweep} (success per level; ivs_drake.campaign.sweeps)", "",
                  "| level | " + " | ".join(controllers) + " |",
                  "|---|" + "---:|" * len(controllers)]
        for level, cells in levels.items():
            lines.append(f"| {level} | " + " | ".join(
                _sweep_cell(cells[c]) if c in cells else "-" for c in controllers) + " |")
    return "\n".join(lines) + ("\n" if lines else "")


def _sweep_cell(cell: dict) -> str:
    text = f"{cell['successes']}/{cell['trials']} ({100 * cell['success_rate']:.0f} %)"
    dominant = cell.get("dominant_failure")
    return text + (f", {dominant} x{cell['failures'][dominant]}" if dominant else "")


def save_sweeps_figure(sweeps: dict, path) -> Path:
    """One panel per sweep: success rate (%) per level, one line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sweeps), figsize=(4.5 * len(sweeps), 4.2), squeeze=False)
    for ax, (sweep, levels) in zip(axes[0], sweeps.items()):
        labels = list(levels)
        controllers = list(dict.fromkeys(c for cells in levels.values() for c in cells))
        for controller in controllers:
            rates = [100 * levels[lv][controller]["success_rate"] if controller in levels[lv]
                     else np.nan for lv in labels]
            ax.plot(range(len(labels)), rates, marker="o", label=controller)
        ax.set_xticks(range(len(labels)), labels, rotation=35, ha="right", fontsize=8)
        ax.set_ylim(-5, 105)
        ax.set_ylabel("success rate (%)")
        ax.set_title(f"sweep: {sweep}")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def write_csv(rows: list[dict], path) -> Path:
    """One line per row, the columns of columns.COLUMNS; None is an empty cell, floats
    are written with repr (round-trip exact). The file is replaced atomically (written
    next to it, then renamed), so an interrupted write never leaves it cut short."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with tmp.open("w", newline="") as stream:
            writer = csv.DictWriter(stream, fieldnames=COLUMNS, extrasaction="raise")
            writer.writeheader()
            for row in rows:
                writer.writerow({key: "" if row.get(key) is None else row[key]
                                 for key in COLUMNS})
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def summary_markdown(stats: dict, params: dict, rows: list[dict],
                     figures: dict | None = None) -> str:
    """The summary table (one line per controller), the campaign's parameters and the
    sections of :func:`.breakdown.breakdown_markdown` (``figures``: its figures; None:
    computed from the rows)."""
    ranges = params.get("ranges", {})
    title = (f"# Campaign: {params.get('scenario')}, {params.get('trials')} trials, "
             f"seed {params.get('seed')}, mode {params.get('mode')}")
    roll = (f"|roll| stratified over {ROLL_BIN_DEG:g} deg bins up to {{roll_deg}} deg "
            "(--stratify-roll)"
            if ranges.get("stratify_roll") else "roll drawn uniform in +-{roll_deg} deg")
    poses = ("Initial poses: position within {radius_m} m of the scenario's, optical axis "
             "within {tilt_deg} deg of the marks' centroid, " + roll + "; candidates the "
             "loader or the true camera refuse are redrawn, so the accepted poses are "
             "biased (see 'Initial poses as sampled'; ivs_drake.campaign.sampling)."
             ).format(**ranges) if ranges else ""
    header = ("| controller | trials | success | 95 % Wilson interval | median final "
              "error (px), successes / failures | worst final "
              "error (px) | median max tracking error (px) | median / worst final position "
              "error (mm) | median / worst final rotation error (deg) | median path ratio | "
              "failures by status |")
    lines = [title, "", poses, "", header,
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for controller, s in stats.items():
        failures = ", ".join(f"{k} {v}" for k, v in s["failures_by_status"].items()) or "-"
        lines.append(f"| {controller} | {s['trials']} | {s['successes']} "
                     f"({100 * s['success_rate']:.0f} %) | "
                     f"{interval_text(s['successes'], s['trials'])} | "
                     f"{_fmt(s['median_final_error_success_px'])} / "
                     f"{_fmt(s['median_final_error_failure_px'])} "
                     f"| {_fmt(s['worst_final_error_px'])} | "
                     f"{_fmt(s['median_max_tracking_error_px'])} | "
                     f"{_fmt(_mm(s['median_final_translation_error_m']))} / "
                     f"{_fmt(_mm(s['worst_final_translation_error_m']))} | "
                     f"{_fmt(s['median_final_rotation_error_deg'])} / "
                     f"{_fmt(s['worst_final_rotation_error_deg'])} | "
                     f"{_fmt(s['median_path_ratio'])} | {failures} |")
    errors = [row for row in rows if row["error"]]
    if errors:
        lines += ["", "Crashed trials:", ""]
        lines += [f"- trial {row['trial']}, {row['controller']}: {row['error']}" for row in errors]
    return "\n".join(lines) + "\n" + breakdown_markdown(
        breakdown(rows, params) if figures is None else figures, params)


#: The final errors below this are drawn at it (a log axis), as a triangle, and counted.
ERROR_FLOOR_PX = 1e-4
#: One colour per outcome in both panels of summary.png: success green, each failure status
#: its own (a status not listed: grey).
OUTCOME_COLOURS = {"success": "tab:green", "fov_exit": "tab:red", "occluded": "tab:purple",
                   "collision": "black", "feature_lost": "tab:brown",
                   "border_margin": "tab:pink", "unreachable": "tab:orange",
                   "joint_limit": "tab:olive", "diverged": "tab:cyan",
                   "timeout": "tab:blue", "local_minimum": "gold",
                   "reconstruction_failed": "darkslategray",
                   "reconstruction_ambiguous": "slategray", "error": "magenta"}


def outcome_colour(outcome: str) -> str:
    """The colour of an outcome in summary.png (:data:`OUTCOME_COLOURS`)."""
    return OUTCOME_COLOURS.get(outcome, "tab:gray")


def save_summary_figure(stats: dict, rows: list[dict], path) -> Path:
    """Two panels in one colour per outcome (:data:`OUTCOME_COLOURS`): outcomes per
    controller (stacked bars), and each row's final error (o a success, x a failure, v an
    error below ERROR_FLOOR_PX drawn at it, their count written)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(stats)
    outcomes = ["success", *sorted({k for s in stats.values() for k in s["failures_by_status"]})]
    colours = {outcome: outcome_colour(outcome) for outcome in outcomes}
    fig, (ax_bar, ax_err) = plt.subplots(1, 2, figsize=(11, 4.2))
    bottom = np.zeros(len(names))
    for outcome in outcomes:
        counts = np.array([stats[c]["successes"] if outcome == "success"
                           else stats[c]["failures_by_status"].get(outcome, 0) for c in names])
        ax_bar.bar(names, counts, bottom=bottom, label=outcome, color=colours[outcome])
        bottom += counts
    ax_bar.set_ylim(0, 1.4 * max(bottom.max(), 1))  # room for the legend
    ax_bar.set_ylabel("trials")
    ax_bar.set_title("outcome per controller")
    ax_bar.legend(fontsize=8)
    plotted, clipped, shown = 0, 0, set()
    for k, controller in enumerate(names):
        for row in (row for row in rows if row["controller"] == controller):
            error = row.get("final_error_px")
            if error is None or not np.isfinite(float(error)):
                continue
            outcome = "success" if row["success"] else row["status"]
            low = float(error) < ERROR_FLOOR_PX
            clipped += low
            ax_err.scatter([k], [max(float(error), ERROR_FLOOR_PX)],
                           marker="v" if low else ("o" if row["success"] else "x"),
                           color=colours.get(outcome, outcome_colour(outcome)),
                           label=outcome if outcome not in shown else None)
            shown.add(outcome)
            plotted += 1
    ax_err.set_xticks(range(len(names)), names)
    if plotted:
        ax_err.set_yscale("log")
        ax_err.legend(fontsize=8)
    else:  # e.g. every trial crashed: no final error to show (a log axis cannot be empty)
        ax_err.set_yticks([])
        ax_err.text(0.5, 0.5, "no trial has a final error", ha="center",
                    va="center", transform=ax_err.transAxes)
    if clipped:
        ax_err.text(0.02, 0.02, f"v: {clipped} errors below {ERROR_FLOOR_PX:g} px, drawn at it",
                    transform=ax_err.transAxes, fontsize=8)
    ax_err.set_ylabel("final error (px RMS)")
    ax_err.set_title("final error per trial")
    for ax in (ax_bar, ax_err):
        ax.tick_params(axis="x", labelrotation=20)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def _values(rows, key) -> list[float]:
    return [float(row[key]) for row in rows
            if row.get(key) is not None and math.isfinite(float(row[key]))]


def _median(values) -> float | None:
    return float(np.median(values)) if values else None


def _mm(metres: float | None) -> float | None:
    return None if metres is None else 1e3 * metres


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.3g}"


def _plain(value):
    """JSON-safe: numpy scalars to Python, NaN/inf to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
