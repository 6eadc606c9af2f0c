"""The command line's parser: the sub-commands run, preview, campaign, plot, compare and
scenarios, their options and their help."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..scenario.choices import CONTROLLERS, MODES, PLANNERS, POTENTIALS, RENDERERS
from .common import MAX_DPI
from .errors import Parser

FIGURE_FORMATS = ("png", "pdf", "svg")  # ivs_drake.report.figure_size.FORMATS (not imported here)
OVERWRITE_HELP = ("replace --out whole even when it is not this command's results folder "
                  "(its files are deleted); without it such a non-empty folder is refused")


def out_path(text: str) -> Path:
    """--out's value; an empty one is refused (it would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"an empty folder name, got {text!r}: give a "
                                         "folder, or leave --out out for the default")
    return Path(text)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command: each sub-command's options and help."""
    parser = Parser(prog="ivs-drake", description=(
        "Image-based visual servoing with path planning in the image (Mezouar & Chaumette "
        "2002), simulated in Drake."))
    commands = parser.add_subparsers(dest="command", parser_class=Parser)
    _add_run(commands)
    _add_campaign(commands)
    _add_preview(commands)
    _add_plot(commands)
    commands.add_parser("scenarios", help="list the built-in scenarios")
    return parser


def _add_run(commands) -> None:
    """``run``'s options: each run option overrides its scenario field."""
    run = commands.add_parser("run", help="plan and servo one task; write results to --out")
    run.add_argument("scenario", nargs="?", default="paper",
                     help="a built-in scenario name (see `ivs-drake scenarios`) or a YAML file "
                          "(default: paper)")
    run.add_argument("--mode", choices=MODES, default=None,
                     help="rendered: Drake camera + OpenCV features; ideal: exact projections; "
                          "default: the scenario's (run.mode, rendered)")
    run.add_argument("--potentials", choices=POTENTIALS, default=None,
                     help="repulsive potentials of the planner: both (Fig. 7), visibility "
                          "(Fig. 6), none (Fig. 5); default: the scenario's")
    run.add_argument("--planner", choices=PLANNERS, default=None,
                     help="auto: the paper's potential field, then the global stage when it "
                          "fails; potential-field: the paper's method alone; global: the "
                          "global stage alone; default: the scenario's (planner.method)")
    run.add_argument("--controller", default=None, metavar="LAW",
                     help=f"the control law: {', '.join(CONTROLLERS)} (planned: the paper's "
                          "method; the others: baselines) or a law a --plugin registers; "
                          "default: the scenario's")
    run.add_argument("--plugin", action="append", default=None, metavar="FILE",
                     help="a Python file registering control laws "
                          "(ivs_drake.core.laws.register_law; docs/extending.md), loaded "
                          "before the scenario; repeatable")
    run.add_argument("--out", type=out_path, default=None,
                     help="results folder, replaced whole when the run has written everything "
                          "(default: out/SCENARIO-MODE-POTENTIALS-CONTROLLER)")
    run.add_argument("--meshcat", action="store_true",
                     help="also serve the live Meshcat viewer on localhost and keep it open "
                          "after the run until Ctrl-C")
    run.add_argument("--verbose", action="store_true",
                     help="also print the plan's d*-range findings: d* scales of "
                          "robot.d_star_uncertainty at which the arm could not follow the "
                          "plan, though it can at the estimate (always in metrics.json)")
    add_figure_options(run)
    run.add_argument("--video", action="store_true",
                     help="write camera.webm (VP8; camera.mp4 where OpenCV encodes H.264, "
                          "camera.gif where no browser format opens): the rendered "
                          "frames with the tracked features, s*(t) and s* (--mode rendered)")
    run.add_argument("--label-image", action="store_true",
                     help="also render the label image every frame: the pixel-exact ground "
                          "truth of occlusion (truth.label_image; 20-30 %% slower; "
                          "--mode rendered)")
    run.add_argument("--renderer", choices=RENDERERS, default=None,
                     help="render engine (truth.renderer): vtk, headless; gl, faster, needs "
                          "an X display (e.g. Xvfb); default: the scenario's (vtk); "
                          "--mode rendered")
    run.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)


def add_figure_options(parser, default_format: str = "default png") -> None:
    """--format, --figure-size and --dpi (run, plot, compare)."""
    parser.add_argument("--format", "--figure-format", dest="formats", default=None,
                        metavar="LIST",
                        help=f"file formats of the figures, a comma list of "
                             f"{', '.join(FIGURE_FORMATS)} (pdf and svg: vector, TrueType "
                             f"fonts; {default_format})")
    parser.add_argument("--figure-size", default=None, metavar="SIZE",
                        help="column (3.5 in wide), page (7.16 in wide: IEEE's two columns) "
                             "or WxH in inches, the text 8 pt; default: each figure's own")
    parser.add_argument("--dpi", type=int, default=110,
                        help=f"resolution of the figures, 1 to {MAX_DPI} (PNG, and the images "
                             "inside PDF/SVG; default 110)")


def _add_plot(commands) -> None:
    """``plot`` and ``compare``."""
    plot = commands.add_parser(
        "plot", help="remake every figure of a run from its time series",
        description="Remake every figure of the run in RUN_DIR (an ivs-drake run's results "
        "folder) from its time series (timeseries.npz, run_data.npz), e.g. in another "
        "format or size.")
    plot.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    plot.add_argument("--out", type=Path, default=None,
                      help="folder of the figures (default: RUN_DIR, replacing its figures)")
    add_figure_options(plot, "default: the formats of RUN_DIR's figures")
    compare = commands.add_parser(
        "compare", help="overlay runs: image error, camera path, camera velocities",
        description="Overlay the runs of the RUN_DIRs (ivs-drake run's results folders): "
        "the image error over time, the camera's path and the camera's velocities, each "
        "run labelled by its folder's name and its controller.")
    compare.add_argument("run_dirs", type=Path, nargs="+", metavar="RUN_DIR")
    compare.add_argument("--out", type=Path, default=Path("out") / "compare",
                         help="folder of the figures (default: out/compare)")
    add_figure_options(compare)


def _add_preview(commands) -> None:
    """``preview``."""
    preview = commands.add_parser(
        "preview", help="render the initial and desired images and run every check a run "
        "makes before moving; write them to --out",
        description="Without moving the arm: render the initial and the desired images (the\n"
        "true camera, rendered mode) and run every check a run makes before it moves\n"
        "(inverse kinematics of both poses, the marks found in both images and their\n"
        "safety, the reconstruction, the plan and its constraint margins, the joint-path\n"
        "check). One verdict per line: PASS, WARN (the run can start), FAIL, SKIP.\n"
        "Writes initial_image.png, desired_image.png and preview.json to --out. Exit code 0\n"
        "when a run could start, 3 when it could not (the reason on the last line), 2 for\n"
        "bad input.", formatter_class=argparse.RawDescriptionHelpFormatter)
    preview.add_argument("scenario", nargs="?", default="paper",
                         help="a built-in scenario name or a YAML file (default: paper)")
    preview.add_argument("--potentials", choices=POTENTIALS, default=None,
                         help="the planner's repulsive potentials (default: the scenario's)")
    preview.add_argument("--planner", choices=PLANNERS, default=None,
                         help="the planner's stages (default: the scenario's)")
    preview.add_argument("--out", type=out_path, default=None,
                         help="folder of the images and preview.json (default: "
                              "out/SCENARIO-preview)")
    preview.add_argument("--renderer", choices=RENDERERS, default=None,
                         help="render engine of the two images (truth.renderer): vtk, "
                              "headless; gl, needs an X display; default: the scenario's")
    preview.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)


def _add_campaign(commands) -> None:
    """``campaign``, with the pose distribution of :mod:`ivs_drake.campaign.sampling`."""
    from ..campaign import sampling

    defaults = sampling.PoseRanges()
    distribution = sampling.__doc__.split("\n\n", 1)[1]
    campaign = commands.add_parser(
        "campaign", help="every controller from many random initial poses; write trials.csv, "
        "summary.md, summary.png, campaign.json to --out",
        description="Run every controller from TRIALS random initial poses drawn around the\n"
        "scenario's initial pose. Rows are appended to trials.csv as trials finish;\n"
        "--resume continues an interrupted campaign. Exit code 0 when the campaign ran\n"
        "(whatever the trials' outcomes), 2 for bad input (an unwritable --out, --resume\n"
        "with other parameters), 3 when it could not finish (e.g. no Dask worker left),\n"
        "130 / 143 / 129 when interrupted by SIGINT / SIGTERM / SIGHUP (every finished row\n"
        "kept).\n\n"
        + distribution,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    campaign.add_argument("scenario", nargs="?", default="paper",
                          help="a built-in scenario name or a YAML file (default: paper)")
    campaign.add_argument("--trials", type=int, default=20,
                          help="number of random initial poses (default: 20)")
    campaign.add_argument("--seed", type=int, default=0,
                          help="campaign seed, an int >= 0 (default: 0)")
    campaign.add_argument("--mode", choices=MODES, default="ideal",
                          help="ideal: exact projections (default); rendered: Drake camera "
                               "+ OpenCV features")
    campaign.add_argument("--renderer", choices=RENDERERS, default=None,
                          help="render engine of a rendered campaign (truth.renderer): vtk, "
                               "headless; gl, faster, needs an X display (e.g. Xvfb); "
                               "default: the scenario's (vtk)")
    campaign.add_argument("--controllers", nargs="+", default=None, metavar="CONTROLLER",
                          help=f"controllers to run (default: all: {' '.join(CONTROLLERS)})")
    campaign.add_argument("--radius-m", type=float, default=defaults.radius_m,
                          help="radius of the ball of camera positions around the scenario's "
                               f"(m, default: {defaults.radius_m})")
    campaign.add_argument("--tilt-deg", type=float, default=defaults.tilt_deg,
                          help="largest angle of the optical axis to the marks' centroid "
                               f"(deg, default: {defaults.tilt_deg})")
    campaign.add_argument("--roll-deg", type=float, default=defaults.roll_deg,
                          help="largest roll about the optical axis, uniform in [-ROLL, ROLL] "
                               f"(deg, default: {defaults.roll_deg})")
    campaign.add_argument("--stratify-roll", action="store_true",
                          help="split the trials evenly over |roll| bins of "
                               f"{sampling.ROLL_BIN_DEG:g} deg up to --roll-deg, each trial's "
                               "|roll| uniform in its bin, either sign (default: roll uniform "
                               "in [-ROLL, ROLL])")
    campaign.add_argument("--obstacles", type=int, default=0, metavar="K",
                          help="draw K obstacles into each trial's workcell where they matter: "
                               "across the lines of sight of the straight-line camera path or "
                               "near the arm's straight-line joint path (seeded; default 0)")
    campaign.add_argument("--max-attempts", type=int, default=defaults.max_attempts,
                          help="candidate poses per trial before the trial fails "
                               f"(default: {defaults.max_attempts})")
    campaign.add_argument("--workers", type=int, default=None,
                          help="local worker processes (default: os.cpu_count(); 1: no pool)")
    campaign.add_argument("--scheduler", default=None, metavar="ADDRESS",
                          help="run on a Dask distributed scheduler (e.g. tcp://host:8786) "
                               "instead of local processes (pip install 'ivs_drake[cluster]')")
    campaign.add_argument("--scheduler-timeout-s", type=float, default=5.0,
                          help="seconds to wait for the scheduler to answer, and to go on "
                               "without any Dask worker before failing (default: 5)")
    campaign.add_argument("--sweep", action="append", default=None, metavar="KIND",
                          help="robustness sweep, repeatable or a comma list: intrinsics, "
                          "dstar, noise, mount (levels: ivs_drake.campaign.sweeps); every "
                          "trial and controller runs at every level")
    campaign.add_argument("--out", type=out_path, default=None,
                          help="results folder (default: out/campaign-SCENARIO-MODE-seedSEED)")
    campaign.add_argument("--resume", action="store_true",
                          help="continue the campaign in --out (the same parameters): the "
                               "rows in its trials.csv are not run again")
