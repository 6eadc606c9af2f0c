"""The glossary at the end of summary.md: every figure of summary.md and every column of
trials.csv (:data:`.columns.COLUMN_DEFINITIONS`) defined."""

from __future__ import annotations

from .columns import COLUMN_DEFINITIONS

#: The figures of summary.md, with their definitions.
FIGURE_DEFINITIONS = {
    "trials": "rows of the controller (one per trial, and per sweep level with sweeps)",
    "success": "rows whose success column is True, with the success rate",
    "95 % Wilson interval": "the Wilson score interval of the success rate k/n at 95 %: "
                            "(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), "
                            "p = k/n, z = 1.96",
    "median final error, successes / failures": "median final_error_px of the successful "
                                                "rows, and of the failed rows, apart",
    "worst final error": "largest final_error_px of the rows that have one",
    "median max tracking error": "median of max_tracking_error_px (planned law only)",
    "final position / rotation error": "median and largest final_translation_error_m (in mm) "
                                       "and final_rotation_error_deg",
    "median path ratio": "median of path_ratio (the camera centre's path length over the "
                         "straight line from its initial to its desired position)",
    "summary.png": "left, the rows per outcome of each controller; right, each row's final "
                   "error on a log axis in its outcome's colour (the same colours), errors "
                   "below 1e-4 px drawn at 1e-4 as triangles and counted",
    "failures by status": "the failed rows counted by status (a run that converged but hid a "
                          "mark, lost one or touched a joint limit counts as converged)",
    "refused candidates": "candidate initial poses refused and redrawn, by reason (one pose "
                          "per trial: with sweeps every level replays it)",
    "trials sampled / expected": "the trials' accepted |roll| per bin, against trials x the "
                                 "bin's share of [0, roll_deg] (a roll uniform in "
                                 "[-roll_deg, roll_deg], before refusals)",
    "success by difficulty": "per controller and bin (lo <= value < hi) of |roll_deg| and of "
                             "initial_rotation_deg: successes / rows (rate, Wilson interval)",
    "stage one alone": "planned rows whose plan stage one (the potential field) made without "
                       "the global stage running, over the planned rows with a plan",
}


def glossary_markdown() -> str:
    """The "Glossary" section: the figures, then the columns of trials.csv."""
    lines = ["", "## Glossary", "", "Figures of this page:", ""]
    lines += [f"- **{name}**: {text}." for name, text in FIGURE_DEFINITIONS.items()]
    lines += ["", "Columns of trials.csv (units in the names):", ""]
    lines += [f"- `{name}`: {text}." for name, text in COLUMN_DEFINITIONS.items()]
    return "\n".join(lines) + "\n"
