"""The command line: ``ivs-drake run [SCENARIO] ...``, ``ivs-drake preview [SCENARIO] ...``,
``ivs-drake campaign [SCENARIO] ...``, ``ivs-drake plot RUN_DIR``, ``ivs-drake compare
RUN_DIR RUN_DIR...`` and ``ivs-drake scenarios``.

Exit codes of ``run``: 0 when the task converged, 3 when it ran and failed (any failure
status: the run's or the plan's); of ``campaign``: 0 when it ran, whatever the trials'
outcomes; of ``preview``: 0 when a run could start, 3 when it could not; of ``plot`` and
``compare``: 0 when the figures are written. 2 for bad usage
or bad input (one line on stderr, no traceback; ``ivs-drake`` alone prints the usage),
1 when the output could not be written once the work was done (a disk that filled up, an
unwritable stdout: one line saying so; ``--out`` is then as it was), 141 when stdout's
reader left (``| head``, silently), 130 / 143 / 129 when interrupted by SIGINT (Ctrl-C) /
SIGTERM / SIGHUP (``run --meshcat`` keeps the run's code when its viewer is closed with
Ctrl-C after the run). Messages show names and paths with their control characters escaped.

``run`` and ``preview`` replace ``--out`` whole once their results are all written, or leave
it as it was; every command holds ``--out``'s lock while it runs (:mod:`.results_folder`).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import time
import warnings
from pathlib import Path

from .interrupts import Interrupted, interrupt_in, signals_interrupt
from .progress import CampaignBar, RunProgress, StatusLine
from .scenario.choices import CONTROLLERS, MODES, PLANNERS, POTENTIALS, RENDERERS
from .terminal import OutputError, PipeClosed, print_line, reason, say

EXIT_OK, EXIT_OUTPUT, EXIT_USAGE, EXIT_FAILED = 0, 1, 2, 3
FIGURE_FORMATS = ("png", "pdf", "svg")  # ivs_drake.report.figure_size.FORMATS (not imported here)
MAX_DPI = 1200  # run --dpi
MAX_TRIALS = 100_000  # campaign --trials (each trial is kept in memory until the summary)
MAX_WORKERS = 256  # campaign --workers (local processes)
MAX_ATTEMPTS = 100_000  # campaign --max-attempts (candidate poses per trial)
MAX_RADIUS_M = 10.0  # campaign --radius-m (the arm reaches less than a metre)
#: Room --out's disk must have (bytes): a run writes 5-15 MB (replay.html grows with the
#: frames), its video up to about 100 MB more, a preview about 0.2 MB.
RUN_BYTES, VIDEO_BYTES, PREVIEW_BYTES = 20_000_000, 100_000_000, 1_000_000
OVERWRITE_HELP = ("replace --out whole even when it is not this command's results folder "
                  "(its files are deleted); without it such a non-empty folder is refused")


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit code 2."""

    def error(self, message):
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _out_path(text: str) -> Path:
    """--out's value; an empty one is refused (it would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"an empty folder name, got {text!r}: give a "
                                         "folder, or leave --out out for the default")
    return Path(text)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ivs-drake", description=(
        "Image-based visual servoing with path planning in the image (Mezouar & Chaumette "
        "2002), simulated in Drake."))
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)
    run = commands.add_parser("run", help="plan and servo one task; write results to --out")
    run.add_argument("scenario", nargs="?", default="paper",
                     help="a built-in scenario name (see `ivs-drake scenarios`) or a YAML file "
                          "(default: paper)")
    run.add_argument("--mode", choices=MODES, default="rendered",
                     help="rendered: Drake camera + OpenCV features; ideal: exact projections")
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
    run.add_argument("--out", type=_out_path, default=None,
                     help="results folder, replaced whole when the run has written everything "
                          "(default: out/SCENARIO-MODE-POTENTIALS-CONTROLLER)")
    run.add_argument("--meshcat", action="store_true",
                     help="also serve the live Meshcat viewer on localhost and keep it open "
                          "after the run until Ctrl-C")
    run.add_argument("--verbose", action="store_true",
                     help="also print the plan's d*-range findings: d* scales of "
                          "robot.d_star_uncertainty at which the arm could not follow the "
                          "plan, though it can at the estimate (always in metrics.json)")
    _add_figure_options(run)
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
    _add_campaign(commands)
    _add_preview(commands)
    _add_plot(commands)
    commands.add_parser("scenarios", help="list the built-in scenarios")
    return parser


def _add_figure_options(parser, default_format: str = "default png") -> None:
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
    plot = commands.add_parser(
        "plot", help="remake every figure of a run from its time series",
        description="Remake every figure of the run in RUN_DIR (an ivs-drake run's results "
        "folder) from its time series (timeseries.npz, run_data.npz), e.g. in another "
        "format or size.")
    plot.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    plot.add_argument("--out", type=Path, default=None,
                      help="folder of the figures (default: RUN_DIR, replacing its figures)")
    _add_figure_options(plot, "default: the formats of RUN_DIR's figures")
    compare = commands.add_parser(
        "compare", help="overlay runs: image error, camera path, camera velocities",
        description="Overlay the runs of the RUN_DIRs (ivs-drake run's results folders): "
        "the image error over time, the camera's path and the camera's velocities, each "
        "run labelled by its folder's name and its controller.")
    compare.add_argument("run_dirs", type=Path, nargs="+", metavar="RUN_DIR")
    compare.add_argument("--out", type=Path, default=Path("out") / "compare",
                         help="folder of the figures (default: out/compare)")
    _add_figure_options(compare)


def _add_preview(commands) -> None:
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
    preview.add_argument("--out", type=_out_path, default=None,
                         help="folder of the images and preview.json (default: "
                              "out/SCENARIO-preview)")
    preview.add_argument("--renderer", choices=RENDERERS, default=None,
                         help="render engine of the two images (truth.renderer): vtk, "
                              "headless; gl, needs an X display; default: the scenario's")
    preview.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)


def _add_campaign(commands) -> None:
    from .campaign import sampling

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
    campaign.add_argument("--out", type=_out_path, default=None,
                          help="results folder (default: out/campaign-SCENARIO-MODE-seedSEED)")
    campaign.add_argument("--resume", action="store_true",
                          help="continue the campaign in --out (the same parameters): the "
                               "rows in its trials.csv are not run again")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ivs-drake`` and ``python -m ivs_drake``; returns the exit code."""
    # a name in a script the figures' font lacks is drawn with boxes: not worth 2 lines each
    warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from font",
                            category=UserWarning)
    try:
        parser = _parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_usage(sys.stderr)
            print("ivs-drake: error: a command is required: run, preview, campaign, plot, "
                  "compare or scenarios (ivs-drake -h for help)", file=sys.stderr)
            return EXIT_USAGE
        if args.command == "scenarios":
            return _list_scenarios()
        if args.command == "campaign":
            return _campaign(args)
        if args.command == "preview":
            return _preview(args)
        if args.command in ("plot", "compare"):
            return _plot(args)
        return _run(args)
    except _UsageError as error:
        say(f"error: {error}")
        return EXIT_USAGE
    except OutputError as error:
        say(f"error: {error}")
        return EXIT_OUTPUT
    except PipeClosed:
        return 128 + signal.SIGPIPE
    except OSError as error:  # a file the command reads or writes (named in the message)
        say(f"error: {reason(error)}")
        return EXIT_OUTPUT
    except KeyboardInterrupt as interrupt:  # Interrupted too: SIGINT, SIGTERM or SIGHUP
        return _interrupted(interrupt)
    except Exception as error:  # e.g. an ImportError: a signal during a module's start
        interrupt = interrupt_in(error)
        if interrupt is None:
            raise
        return _interrupted(interrupt)


def _interrupted(interrupt: KeyboardInterrupt) -> int:
    """The exit code of an interrupted command, said in one line (unless said already)."""
    if not getattr(interrupt, "reported", False):
        name = getattr(interrupt, "name", None)
        say("interrupted" + (f" by {name}" if name else ""))
    return 128 + getattr(interrupt, "signum", signal.SIGINT)


def _list_scenarios() -> int:
    import textwrap

    from .scenario import builtin_scenarios, load_scenario

    for name in builtin_scenarios():
        description = " ".join(load_scenario(name).description.split())
        print_line(textwrap.fill(description, width=100, initial_indent=f"{name:<12} ",
                            subsequent_indent=" " * 13, break_long_words=False,
                            break_on_hyphens=False))
    return EXIT_OK


def _drake_scenario(name: str):
    """The scenario SCENARIO names (built-in or a YAML file), with the robot section the
    Drake diagram needs; _UsageError naming the file and the field otherwise."""
    from .scenario import load_scenario
    from .scenario.scenario import shadows_builtin

    if shadows_builtin(name):
        say(f"{name}: read the file {os.path.join('.', name)}, not the built-in scenario "
             f"{name} (a file of that name is here)")
    try:
        scenario = load_scenario(name)
    except ValueError as error:  # names the file and the field
        raise _UsageError(str(error)) from None
    if scenario.robot is None:
        raise _UsageError(f"{name}: robot: missing (the Drake diagram needs the arm's "
                          "placement)")
    return scenario


def _placed(scenario):
    """(BasePlacement, the scenario with robot.X_WBase set): the base placement search
    (:mod:`ivs_drake.drake.base_placement`) when the scenario gives no base; _UsageError
    when the search has no cell to try."""
    from .drake.base_placement import place_scenario_base, with_placed_base

    try:
        with StatusLine().ticking("placing the arm's base"):
            placement = place_scenario_base(scenario)
    except ValueError as error:
        raise _UsageError(str(error)) from None
    if placement.placed:
        print(f"{scenario.name}: robot.X_WBase not given: the base placed at "
              f"{placement.where()} ({placement.cells} cells, {placement.time_s:.1f} s; best "
              f"cell {placement.status})", file=sys.stderr)
    return placement, with_placed_base(scenario)


def _hold_lock(stack: contextlib.ExitStack, out: Path) -> None:
    """Hold the lock of the results folder ``out`` until ``stack`` closes
    (:func:`.results_folder.lock_folder`); _UsageError naming the holder when another
    process holds it."""
    from .results_folder import lock_folder

    try:
        stack.enter_context(lock_folder(Path(os.path.realpath(out))))
    except ValueError as error:
        raise _UsageError(f"--out {error}") from None


@contextlib.contextmanager
def _results_folder(out: Path, marker: str, *, overwrite: bool, need_bytes: int, what: str):
    """Lock ``out`` and yield its partial folder (:class:`.results_folder.StagedFolder`,
    whose ``commit()`` replaces ``out`` whole) with SIGINT and SIGTERM raising Interrupted;
    _UsageError when ``out`` is locked or refused. An exception or a signal before the
    commit removes the partial folder and says on stderr that ``out`` is as it was."""
    from .results_folder import StagedFolder

    with contextlib.ExitStack() as stack:
        _hold_lock(stack, out)
        try:
            staged = StagedFolder(out, marker, overwrite=overwrite, need_bytes=need_bytes,
                                  what=what)
        except ValueError as error:
            raise _UsageError(f"--out {error}") from None
        except OSError as error:
            raise _UsageError(f"--out {out}: cannot write there ({error.strerror})") from None
        if staged.restored:
            say(f"{out}: put back the earlier results (their replace was cut short by a "
                 "kill)")
        try:
            with signals_interrupt():
                yield staged
        except OSError as error:  # e.g. the disk filled up while writing the results
            if staged.committed:
                raise
            staged.discard()
            raise OutputError(f"the results could not be written ({reason(error)}); its "
                               f"partial output was removed and {out} is as it was") from None
        except BaseException as error:
            if staged.committed:
                raise
            staged.discard()
            interrupt = interrupt_in(error)  # a signal, maybe inside a module's start
            why = (f"interrupted by {interrupt.name}" if isinstance(interrupt, Interrupted)
                   else "interrupted" if interrupt is not None
                   else f"stopped by {type(error).__name__}")
            say(f"{why}; its partial output was removed and {out} is as it was")
            (interrupt or error).reported = True  # the one line main would print otherwise
            if interrupt is not None and interrupt is not error:
                raise interrupt from None
            raise
        finally:
            if not staged.committed:
                staged.discard()


def _with_renderer(scenario, renderer: str | None, mode: str):
    """The scenario with truth.renderer set to ``renderer`` (None: its own); _UsageError
    when --renderer is given without --mode rendered, or when a rendered run could not use
    the renderer (no X display for gl)."""
    if renderer is not None and mode != "rendered":
        raise _UsageError("--renderer needs --mode rendered (an ideal run renders no image)")
    if renderer is not None:
        from .scenario import with_overrides

        scenario = with_overrides(scenario, **{"truth.renderer": renderer})
    if mode == "rendered":
        from .drake.camera import check_renderer

        if scenario.camera.skew_px != 0:
            raise _UsageError(f"{scenario.name}: camera.skew_px: must be 0 for a rendered run "
                              f"(Drake's cameras have no skew; --mode ideal takes it), got "
                              f"{scenario.camera.skew_px:g}")
        try:
            check_renderer(scenario.truth.renderer)
        except ValueError as error:
            raise _UsageError(str(error)) from None
    return scenario


def _figure_options(args) -> dict:
    """The figure options of run, plot and compare (formats, size, dpi); _UsageError for a
    bad one."""
    if not 1 <= args.dpi <= MAX_DPI:
        raise _UsageError(f"--dpi must be in [1, {MAX_DPI}], got {args.dpi}")
    from .report.figure_size import parse_figure_size, parse_formats

    try:
        formats = None if args.formats is None else parse_formats(args.formats)
        return {"formats": formats, "dpi": args.dpi, "size": parse_figure_size(args.figure_size)}
    except ValueError as error:
        raise _UsageError(str(error)) from None


def _law(args, scenario):
    """The run's law (:class:`ivs_drake.core.laws.LawSpec`): --controller or the scenario's,
    after the --plugin files registered theirs; _UsageError for an unknown one."""
    from .core.laws import law_spec

    try:
        return law_spec(args.controller or scenario.control.law, "--controller")
    except ValueError as error:
        raise _UsageError(str(error)) from None


def _load_plugins(paths) -> None:
    from .core.laws import load_plugin

    for path in paths or ():
        try:
            load_plugin(path)
        except ValueError as error:
            raise _UsageError(f"--plugin {error}") from None


def _run(args) -> int:
    _load_plugins(args.plugin)
    scenario = _drake_scenario(args.scenario)
    law = _law(args, scenario)
    controller = law.name
    for flag, value in (("--potentials", args.potentials), ("--planner", args.planner)):
        if not law.tracks_plan and value:
            raise _UsageError(f"{flag} applies to a controller that tracks a plan (planned), "
                              f"not {controller}")
    potentials = (args.potentials or scenario.planner.potentials) if law.tracks_plan else None
    figures = _figure_options(args)
    figures["formats"] = figures["formats"] or ("png",)
    for flag, value in (("--video", args.video), ("--label-image", args.label_image)):
        if value and args.mode != "rendered":
            raise _UsageError(f"{flag} needs --mode rendered (an ideal run renders no image)")
    if args.label_image:
        from .scenario import with_overrides

        scenario = with_overrides(scenario, **{"truth.label_image": True})
    scenario = _with_renderer(scenario, args.renderer, args.mode)
    placement, scenario = _placed(scenario)
    final = args.out or Path("out") / "-".join(
        part for part in (folder_name(scenario.name), args.mode, potentials, controller) if part)
    with _results_folder(final, "metrics.json", overwrite=args.overwrite,
                         need_bytes=RUN_BYTES + (VIDEO_BYTES if args.video else 0),
                         what="a run" + (" with --video" if args.video else "")) as staged:
        return _run_into(args, scenario, placement, controller, potentials, staged, final,
                         figures)


def _run_into(args, scenario, placement, controller, potentials, staged, final,
              figures) -> int:
    """The run of :func:`_run`, its results written to ``staged.path`` and moved to
    ``final`` (``staged.commit()``) once they are all written."""
    out = staged.path
    from .drake.joint_path_check import is_d_star_finding
    from .drake.run import run_drake
    from .drake.visualization import save_recording, start_meshcat
    from .report.metrics import run_metrics, write_metrics
    from .report.timeseries import run_series, write_series
    from .servo.supervisor import honest_metrics

    meshcat = start_meshcat(quiet=True)  # it records replay.html; the viewer: --meshcat
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
    print(f"{scenario.name}: {args.mode} mode, controller {controller}"
          + (f", potentials {potentials}" if potentials else ""), file=sys.stderr)
    progress = RunProgress()
    video = None
    if args.video:
        from .report.video import CameraVideo

        video = CameraVideo(out / "camera", 1.0 / scenario.camera.period_s,
                            ids=scenario.mark_ids())
    try:
        with progress.ticking("before the first frame (the plan and its checks)"):
            run = run_drake(scenario, mode=args.mode, controller=controller,
                            potentials=potentials, planner=args.planner, meshcat=meshcat,
                            progress=progress, on_frame=None if video is None else video.add)
    finally:
        progress.end()
        if video is not None:
            video.close()
    metrics = honest_metrics(run_metrics(run, scenario, mode=args.mode, potentials=potentials,
                                         controller=controller))
    metrics["base_placement"] = placement.to_dict()  # where the base is, and how it got there
    series = run_series(run, scenario, mode=args.mode, potentials=potentials)
    write_series(series, out)  # the figures' data: ivs-drake plot draws them again
    save_recording(meshcat, out / "replay.html")
    from .report.figures import save_figures  # matplotlib: not in memory during the run

    save_figures(series, out, **figures)
    write_metrics(metrics, out / "metrics.json")  # the folder's marker: written last
    staged.commit()
    if video is not None:  # where it is now, in the results folder
        print(f"video: {video.describe(folder=final)}", file=sys.stderr)
    for warning in (metrics["plan"].get("warnings") or []):  # all in metrics.json
        if not is_d_star_finding(warning):
            print(f"warning: {warning}", file=sys.stderr)
        elif args.verbose:
            print(f"d* range: {warning}", file=sys.stderr)
    try:
        print_line(_summary(metrics, final))
    except OutputError as error:
        raise OutputError(f"{error}; the run's results are in {final}") from None
    code = EXIT_OK if metrics["run"]["status"] == "converged" else EXIT_FAILED
    if args.meshcat:
        try:  # (the message inside: a Ctrl-C right after it must not become exit 130)
            print("Meshcat stays open; Ctrl-C to quit.", file=sys.stderr)
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:  # closing the viewer: the run's own exit code
            print("Meshcat closed.", file=sys.stderr)
    return code


def _plot(args) -> int:
    """``plot RUN_DIR`` (:func:`ivs_drake.report.replot.replot`) and ``compare RUN_DIR...``
    (:func:`ivs_drake.report.compare.compare_runs`), holding --out's lock."""
    figures = _figure_options(args)
    from .report.timeseries import SeriesError, check_run_folder

    out = args.out if args.out is not None else args.run_dir
    try:  # before the lock, which creates --out's parent (read again under the lock)
        for folder in [args.run_dir] if args.command == "plot" else args.run_dirs:
            check_run_folder(folder)
    except SeriesError as error:
        raise _UsageError(str(error)) from None
    with contextlib.ExitStack() as stack:
        _hold_lock(stack, out)
        try:
            if args.command == "plot":
                from .report.replot import replot

                written = replot(args.run_dir, out, **figures)
            else:
                from .report.compare import compare_runs

                written = compare_runs(args.run_dirs, out, **{
                    **figures, "formats": figures["formats"] or ("png",)})
        except SeriesError as error:
            raise _UsageError(str(error)) from None
        except OSError as error:
            raise _UsageError(f"--out {out}: cannot write there ({error.strerror})") from None
    print(f"{len(written)} files -> {out}")
    return EXIT_OK


def _preview(args) -> int:
    scenario = _with_renderer(_drake_scenario(args.scenario), args.renderer, "rendered")
    out = args.out or Path("out") / f"{folder_name(scenario.name)}-preview"

    from .drake.preview import preview_task, write_preview

    with _results_folder(out, "preview.json", overwrite=args.overwrite,
                         need_bytes=PREVIEW_BYTES, what="a preview") as staged:
        with StatusLine().ticking("preview (the images, the plan and its checks)"):
            preview = preview_task(scenario, potentials=args.potentials, planner=args.planner)
        write_preview(scenario, preview, staged.path)
        staged.commit()
    for line in preview.lines():
        print_line(line)
    if preview.ready:
        print_line(f"ready: a run can start ({preview.time_s:.1f} s) -> {out}")
        return EXIT_OK
    print_line(f"not ready: {preview.reason} -> {out}")
    return EXIT_FAILED


def folder_name(name: str, limit: int = 64) -> str:
    """A scenario name made a safe folder name: letters, digits, ".", "_" and "-" only (any
    other character, "/" included, becomes "_"), no leading "." or "-", at most `limit`
    characters; "scenario" when nothing is left. An absolute name or one with "../.."
    cannot write outside out/."""
    safe = "".join(c if c.isascii() and (c.isalnum() or c in "._-") else "_" for c in name)
    safe = safe.lstrip(".-")[:limit]
    return safe or "scenario"


#: The longest reason a failed run's summary line quotes (metrics.json has it whole).
SUMMARY_REASON_CHARS = 600


def _summary(metrics: dict, out: Path) -> str:
    """The run's one line: its status and, for a failure, why (the run's message: which
    mark, part, border, frame or planned step), then its figures."""
    run, plan = metrics["run"], metrics["plan"]
    parts = [run["status"]]
    if run["status"] != "converged" and run.get("message"):
        reason = " ".join(str(run["message"]).split())
        if len(reason) > SUMMARY_REASON_CHARS:
            reason = reason[:SUMMARY_REASON_CHARS - 3] + "..."
        parts[0] = f"{run['status']}: {reason}"
    if plan and plan.get("status") and plan["status"] != "converged":
        parts.append(f"plan {plan['status']}")
    for key, label, unit in (("final_error_px", "final error", "px RMS"),
                             ("max_tracking_error_px", "max tracking error", "px"),
                             ("frames", "frames", ""),
                             ("sim_time_s", "simulated", "s"),
                             ("real_time_factor", "real-time factor", "")):
        value = run.get(key)
        if value is not None:
            text = f"{value:.3g}" if isinstance(value, float) else str(value)
            parts.append(f"{label} {text}{' ' + unit if unit else ''}")
    hidden = run.get("hidden_mark_frames") or {}
    parts.append("no mark hidden" if not hidden else f"hidden frames {hidden}")
    return f"{'; '.join(parts)} -> {out}"


def _campaign(args) -> int:
    from .campaign import PoseRanges
    from .campaign.runner import check_controllers
    from .campaign.scheduler import scheduler_address
    from .campaign.sweeps import sweep_levels

    if args.scheduler is not None:  # before anything runs
        if args.workers is not None:
            raise _UsageError("--workers applies to local processes, not with --scheduler "
                              "(the scheduler's workers run the trials)")
        try:
            args.scheduler = scheduler_address(args.scheduler)
        except ValueError as error:
            raise _UsageError(str(error)) from None
    scenario = _placed(_drake_scenario(args.scenario))[1]  # once: the trials share it
    try:
        controllers = check_controllers(
            None if args.controllers is None
            else [name for item in args.controllers for name in item.split(",") if name])
        ranges = PoseRanges(args.radius_m, args.tilt_deg, args.roll_deg, args.max_attempts,
                            args.stratify_roll, args.obstacles)
        levels = None if args.sweep is None else sweep_levels(scenario, args.sweep)
    except ValueError as error:
        raise _UsageError(str(error)) from None
    scenario = _with_renderer(scenario, args.renderer, args.mode)
    if not 1 <= args.trials <= MAX_TRIALS:
        raise _UsageError(f"--trials must be in [1, {MAX_TRIALS}], got {args.trials}")
    if not (math.isfinite(args.scheduler_timeout_s) and args.scheduler_timeout_s > 0):
        raise _UsageError("--scheduler-timeout-s must be finite and > 0, got "
                          f"{args.scheduler_timeout_s}")
    if args.seed < 0:
        raise _UsageError(f"--seed must be >= 0, got {args.seed}")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise _UsageError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    if args.max_attempts > MAX_ATTEMPTS:
        raise _UsageError(f"--max-attempts must be <= {MAX_ATTEMPTS}, got {args.max_attempts}")
    if args.radius_m > MAX_RADIUS_M:
        raise _UsageError(f"--radius-m must be <= {MAX_RADIUS_M:g} m, got {args.radius_m}")
    out = args.out or Path("out") / (f"campaign-{folder_name(scenario.name)}-{args.mode}-"
                                     f"seed{args.seed}")
    with contextlib.ExitStack() as stack:
        _hold_lock(stack, out)
        return _campaign_in(args, scenario, controllers, ranges, levels, out)


def _campaign_in(args, scenario, controllers, ranges, levels, out) -> int:
    """The campaign of :func:`_campaign` into ``out``, whose lock the caller holds."""
    from .campaign import (
        CampaignError,
        campaign_params,
        connect_scheduler,
        run_campaign,
        summarize,
        summarize_sweeps,
    )
    from .campaign.store import CampaignFolder, check_writable, read_rows

    runs = args.trials * len(controllers) * (len(levels) if levels else 1)
    params = campaign_params(scenario, source=args.scenario, trials=args.trials, seed=args.seed,
                             mode=args.mode, controllers=controllers, ranges=ranges,
                             workers=None if args.scheduler else args.workers,
                             scheduler=args.scheduler, levels=levels)
    try:
        check_writable(out, runs)  # before anything runs (the scheduler too)
    except ValueError as error:
        raise _UsageError(f"--out {error}") from None
    client = None
    if args.scheduler:
        try:
            client = connect_scheduler(args.scheduler, args.scheduler_timeout_s)
        except ValueError as error:
            raise _UsageError(str(error)) from None
    try:
        try:
            folder = CampaignFolder.open(out, params, resume=args.resume, runs=runs)
        except ValueError as error:
            raise _UsageError(f"--out {error}") from None
        print(f"{scenario.name}: campaign of {args.trials} trials x {len(controllers)} "
              "controllers" + (f" x {len(levels)} sweep levels" if levels else "") + ", "
              f"{args.mode} mode, seed {args.seed}, "
              + (f"scheduler {args.scheduler}" if client else f"{args.workers or 'all'} workers")
              + (f"; resumed: {folder.resumed} of {runs} runs already done" if args.resume
                 else ""), file=sys.stderr)
        bar = CampaignBar()

        def stopped(why: str) -> str:
            folder.close()
            bar.end()
            kept = len(read_rows(folder.csv_path))
            return (f"{why}; {kept} of {runs} runs kept in {folder.csv_path} (--resume "
                    "continues the campaign)")

        try:
            with signals_interrupt():
                run_campaign(scenario, trials=args.trials, seed=args.seed, mode=args.mode,
                             controllers=controllers, ranges=ranges, workers=args.workers,
                             client=client, progress=bar, levels=levels,
                             skip=folder.finished_keys(), on_row=folder.append,
                             no_worker_timeout_s=args.scheduler_timeout_s)
        except Interrupted as interrupt:
            say(stopped(f"interrupted by {interrupt.name}"))
            return 128 + interrupt.signum
        except KeyboardInterrupt:
            say(stopped("interrupted"))
            return 128 + signal.SIGINT
        except CampaignError as error:
            say(f"error: {stopped(str(error))}")
            return EXIT_FAILED
        except OSError as error:  # e.g. the disk filled up while appending a row
            why = f"cannot write {error.filename or folder.csv_path} ({error.strerror})"
            try:
                message = stopped(why)
            except OSError:
                message = why
            say(f"error: {message}")
            return EXIT_FAILED
        except ValueError as error:
            raise _UsageError(str(error)) from None
        except Exception as error:  # e.g. an ImportError: a signal during a module's start
            interrupt = interrupt_in(error)
            if not isinstance(interrupt, Interrupted):
                raise
            say(stopped(f"interrupted by {interrupt.name}"))
            return 128 + interrupt.signum
    finally:
        if client is not None:
            client.close()
    try:
        folder.finish()
    except OSError as error:  # e.g. the disk filled up; the rows are all in trials.csv
        say(f"error: cannot write the outputs in {out} ({error.strerror}); every run is in "
             f"{folder.csv_path} (--resume writes them)")
        return EXIT_FAILED
    rows = folder.rows
    for controller, stats in summarize(rows).items():
        print_line(f"{controller}: {stats['successes']}/{stats['trials']} succeeded")
    for sweep, by_level in summarize_sweeps(rows).items():
        for level, cells in by_level.items():
            print_line(f"sweep {sweep}, {level}: " + ", ".join(
                f"{c} {cell['successes']}/{cell['trials']}" for c, cell in cells.items()))
    print_line(f"-> {out}")
    return EXIT_OK
