"""How a campaign's poses were sampled, and its success by difficulty (summary.md).

- Redraws (:func:`redraw_figures`): the candidate poses refused before each trial's
  accepted one, counted by kind (:data:`.sampling.REDRAW_REASONS`), one pose per trial
  (with sweeps every level replays it).
- Sampled |roll| (:func:`roll_counts`): the accepted poses per |roll| bin of
  :data:`DIFFICULTY_BINS_DEG` against what a roll uniform in [-roll_deg, roll_deg] gives
  (trials x the bin's share of [0, roll_deg]): refusals are more frequent at some rolls,
  so the accepted rolls are biased.
- Success by difficulty (:func:`success_by_bin`): per controller and bin of |roll_deg|
  and of initial_rotation_deg (the angle of R_DC), successes over rows; with sweeps the
  levels are pooled, as in the main table.
- Stages of the plans (:func:`plan_stages`): of the planned law's rows with a plan, those
  stage one (the potential field) made alone, those whose path is the global stage's, and
  those where the global stage ran but stage one's path was kept.

Each rate in summary.md comes with its 95 % Wilson interval (:mod:`.intervals`).
"""

from __future__ import annotations

from collections import Counter

from .intervals import interval_text, rate_text
from .sampling import REDRAW_REASONS, reasons_of, roll_bins

#: The difficulty bins (lo_deg, hi_deg) of |roll| and of the initial rotation angle.
DIFFICULTY_BINS_DEG = tuple(roll_bins(180.0))
#: The binned quantities: (row key, its name in summary.md).
BINNED = (("roll_deg", "abs(roll)"), ("initial_rotation_deg", "initial rotation (angle of R_DC)"))


def trial_rows(rows: list[dict]) -> list[dict]:
    """One row per trial (the first of each): its pose and redraws."""
    return list({row["trial"]: row for row in reversed(rows)}.values())[::-1]


def bin_index(value, bins=DIFFICULTY_BINS_DEG) -> int | None:
    """The index of the bin (lo <= |value| < hi; the last one includes its hi) of
    ``value`` (deg), None when it is None or outside every bin."""
    if value is None:
        return None
    value = abs(float(value))
    for k, (lo, hi) in enumerate(bins):
        if lo <= value < hi or (k == len(bins) - 1 and value == hi):
            return k
    return None


def redraw_figures(rows: list[dict]) -> dict:
    """{trials, drawn (trials with an accepted pose), redraws (total), by_reason {kind:
    candidates}} of the rows, one pose per trial."""
    trials = trial_rows(rows)
    by_reason: Counter = Counter()
    for row in trials:
        by_reason.update(reasons_of(row.get("redraw_reasons")))
    order = list(REDRAW_REASONS)
    return {"trials": len(trials),
            "drawn": sum(row.get("roll_deg") is not None for row in trials),
            "redraws": sum(row.get("redraws") or 0 for row in trials),
            "by_reason": dict(sorted(by_reason.items(), key=lambda item: (
                order.index(item[0]) if item[0] in order else len(order), item[0])))}


def roll_counts(rows: list[dict], roll_deg: float, bins=DIFFICULTY_BINS_DEG) -> dict:
    """{sampled: trials per |roll| bin, expected: what roll uniform in [-roll_deg, roll_deg]
    gives for as many drawn trials (drawn x overlap of the bin with [0, roll_deg] /
    roll_deg; roll_deg 0: all in the first bin)}."""
    drawn = [row for row in trial_rows(rows) if row.get("roll_deg") is not None]
    sampled = [0] * len(bins)
    for row in drawn:
        k = bin_index(row["roll_deg"], bins)
        if k is not None:
            sampled[k] += 1
    if roll_deg > 0:
        shares = [max(0.0, min(hi, roll_deg) - lo) / roll_deg for lo, hi in bins]
    else:
        shares = [1.0] + [0.0] * (len(bins) - 1)
    return {"sampled": sampled, "expected": [len(drawn) * share for share in shares]}


def success_by_bin(rows: list[dict], key: str, bins=DIFFICULTY_BINS_DEG) -> dict:
    """{controller: [[successes, rows] per bin of |row[key]|]} (rows without the value, a
    trial without a pose, are left out)."""
    out: dict[str, list[list[int]]] = {}
    for row in rows:
        cells = out.setdefault(row["controller"], [[0, 0] for _ in bins])
        k = bin_index(row.get(key), bins)
        if k is not None:
            cells[k][0] += bool(row["success"])
            cells[k][1] += 1
    return out


def plan_stages(rows: list[dict]) -> dict:
    """Of the planned law's rows with a plan (plan_stage set): {plans, stage_one_alone,
    global_path, stage_one_kept (the global stage ran, stage one's path kept),
    stage_one_statuses {status: rows} of the global paths, chosen_by {rule: rows}: what
    chose the reconstruction}."""
    planned = [row for row in rows if row["controller"] == "planned" and row.get("plan_stage")]
    global_path = [row for row in planned if row["plan_stage"] == "global"]
    return {"plans": len(planned),
            "stage_one_alone": sum(row["plan_stage"] == "potential_field"
                                   and not row.get("global_stage_ran") for row in planned),
            "global_path": len(global_path),
            "stage_one_kept": sum(row["plan_stage"] == "potential_field"
                                  and bool(row.get("global_stage_ran")) for row in planned),
            "stage_one_statuses": dict(sorted(Counter(
                row.get("stage_one_status") or "-" for row in global_path).items())),
            "chosen_by": dict(sorted(Counter(
                row.get("reconstruction_chosen_by") or "-" for row in planned).items()))}


def breakdown(rows: list[dict], params: dict) -> dict:
    """Every figure of this module for campaign.json ("breakdown")."""
    roll_deg = float((params.get("ranges") or {}).get("roll_deg", 180.0))
    return {"bins_deg": [list(b) for b in DIFFICULTY_BINS_DEG],
            "redraws": redraw_figures(rows), "roll_counts": roll_counts(rows, roll_deg),
            "success_by_bin": {key: success_by_bin(rows, key) for key, _ in BINNED},
            "plan_stages": plan_stages(rows)}


def breakdown_markdown(figures: dict, params: dict) -> str:
    """The sections of summary.md from :func:`breakdown`'s figures."""
    ranges = params.get("ranges") or {}
    labels = [f"{lo:g}-{hi:g}" for lo, hi in figures["bins_deg"]]
    return "\n".join([*_redraws_lines(figures["redraws"]),
                      *_roll_lines(figures["roll_counts"], labels, ranges),
                      *_success_lines(figures["success_by_bin"], labels),
                      *_stage_lines(figures["plan_stages"])]) + "\n"


def _redraws_lines(redraws: dict) -> list[str]:
    trials, total = redraws["trials"], redraws["redraws"]
    lines = ["", "## Initial poses as sampled", "",
             (f"{redraws['drawn']} of {trials} trials got a valid initial pose, after {total} "
             f"refused candidates ({total / max(trials, 1):.2f} a trial); every refused "
             "candidate was redrawn from the same distribution. Refusals by reason:"), "",
             "| reason | candidates | share |", "|---|---:|---:|"]
    for kind, count in redraws["by_reason"].items():
        text = REDRAW_REASONS.get(kind, kind)
        lines.append(f"| {text} (`{kind}`) | {count} | {100 * count / total:.0f} % |")
    true_camera = sum(redraws["by_reason"].get(k, 0) for k in ("hidden", "cut_by_border"))
    lines += [(f"| total (loader {total - true_camera}, true camera not seeing every mark "
              f"whole {true_camera}) | {total} | |")]
    return lines


def _roll_lines(counts: dict, labels: list[str], ranges: dict) -> list[str]:
    roll = ranges.get("roll_deg")
    drawn = ("|roll| drawn in its bin, the trials split evenly over the bins of "
             "--stratify-roll" if ranges.get("stratify_roll")
             else f"roll drawn uniform in +-{roll} deg")
    return ["", (f"Accepted poses per |roll| bin ({drawn}; accepted poses follow the "
            "distribution conditioned on validity), against a roll uniform in "
            f"+-{roll} deg:"), "",
            "| abs(roll) (deg) | " + " | ".join(labels) + " |",
            "|---|" + "---:|" * len(labels),
            "| trials sampled | " + " | ".join(str(n) for n in counts["sampled"]) + " |",
            f"| expected, roll uniform in +-{roll} deg | "
            + " | ".join(f"{n:.1f}" for n in counts["expected"]) + " |"]


def _success_lines(by_key: dict, labels: list[str]) -> list[str]:
    lines = ["", "## Success by difficulty", "",
             "Successes / rows per bin (success rate, its 95 % Wilson interval):"]
    for key, name in BINNED:
        lines += ["", f"| controller \\ {name} (deg) | " + " | ".join(labels) + " |",
                  "|---|" + "---:|" * len(labels)]
        for controller, cells in by_key[key].items():
            lines.append(f"| {controller} | " + " | ".join(rate_text(k, n) for k, n in cells)
                         + " |")
    return lines


def _stage_lines(stages: dict) -> list[str]:
    plans = stages["plans"]
    if plans == 0:
        return ["", "## Planned law: the stage of the plan", "", "No plan in these rows."]
    alone = stages["stage_one_alone"]
    statuses = ", ".join(f"{k} {v}" for k, v in stages["stage_one_statuses"].items()) or "-"
    return ["", "## Planned law: the stage of the plan", "",
            (f"Stage one alone (the potential field) made {alone} of {plans} plans "
            f"({100 * alone / plans:.0f} %, 95 % Wilson interval "
            f"{interval_text(alone, plans)}); the global stage's path was used in "
            f"{stages['global_path']} (stage one's status then: {statuses}); the global "
            f"stage ran but stage one's path was kept in {stages['stage_one_kept']}."),
            "", "The reconstruction's decomposition was chosen by (plans): "
            + ", ".join(f"{k} {v}" for k, v in stages["chosen_by"].items()) + "."]
