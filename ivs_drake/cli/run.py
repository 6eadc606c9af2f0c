"""``ivs-drake run``: plan and servo one task, its results written to --out (replaced whole
once they are all written)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..progress import RunProgress
from ..terminal import OutputError, print_line
from .common import (
    RUN_BYTES,
    VIDEO_BYTES,
    check_rendered,
    drake_scenario,
    figure_options,
    folder_name,
    load_plugins,
    placed,
    staged_results,
    with_options,
)
from .errors import EXIT_FAILED, EXIT_OK, UsageError


def run_law(scenario):
    """The run's law (:class:`ivs_drake.core.laws.LawSpec`): control.law, after the
    --plugin files registered theirs and --controller overrode it."""
    from ..core.laws import law_spec

    return law_spec(scenario.control.law)


def run_command(args) -> int:
    """``run``: the plugins loaded, the scenario loaded with the options in its fields (each
    checked before anything runs), its base placed for the scenario as given, then the
    run into --out (:func:`_run_into`)."""
    load_plugins(args.plugin)
    loaded = drake_scenario(args.scenario)
    options = {"mode": args.mode, "controller": args.controller, "potentials": args.potentials,
               "planner": args.planner, "renderer": args.renderer,
               "label_image": True if args.label_image else None}
    scenario = with_options(loaded, options)
    law, mode = run_law(scenario), scenario.run.mode
    controller = law.name
    for flag, value in (("--potentials", args.potentials), ("--planner", args.planner)):
        if not law.tracks_plan and value:
            raise UsageError(f"{flag} applies to a controller that tracks a plan (planned), "
                             f"not {controller}")
    potentials = scenario.planner.potentials if law.tracks_plan else None
    figures = figure_options(args)
    figures["formats"] = figures["formats"] or ("png",)
    for flag, value in (("--video", args.video), ("--label-image", args.label_image)):
        if value and mode != "rendered":
            raise UsageError(f"{flag} needs --mode rendered (an ideal run renders no image)")
    check_rendered(scenario, args.renderer)
    placement, with_base = placed(loaded)  # the base for the scenario as given
    scenario = with_options(with_base, options)
    final = args.out or Path("out") / "-".join(
        part for part in (folder_name(scenario.name), mode, potentials, controller) if part)
    with staged_results(final, "metrics.json", overwrite=args.overwrite,
                        need_bytes=RUN_BYTES + (VIDEO_BYTES if args.video else 0),
                        what="a run" + (" with --video" if args.video else "")) as staged:
        return _run_into(args, scenario, placement, potentials, staged, final, figures)


def _run_into(args, scenario, placement, potentials, staged, final, figures) -> int:
    """The run of :func:`run_command`, its results written to ``staged.path`` and moved to
    ``final`` (``staged.commit()``) once they are all written."""
    out = staged.path
    from ..drake.joint_path_check import is_d_star_finding
    from ..drake.run import run_drake
    from ..drake.visualization import save_recording, start_meshcat
    from ..memory import release_free_memory
    from ..report.metrics import run_metrics, write_metrics
    from ..report.timeseries import run_series, write_series
    from ..servo.supervisor import honest_metrics

    meshcat = start_meshcat(quiet=True)  # it records replay.html; the viewer: --meshcat
    if args.meshcat:
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
    mode, controller = scenario.run.mode, scenario.control.law
    print(f"{scenario.name}: {mode} mode, controller {controller}"
          + (f", potentials {potentials}" if potentials else ""), file=sys.stderr)
    progress = RunProgress()
    video = None
    if args.video:
        from ..report.video import CameraVideo

        video = CameraVideo(out / "camera", 1.0 / scenario.camera.period_s,
                            ids=scenario.mark_ids())
    try:
        with progress.ticking("before the first frame (the plan and its checks)"):
            run = run_drake(scenario, meshcat=meshcat, progress=progress,
                            on_frame=None if video is None else video.add)
    finally:
        progress.end()
        if video is not None:
            video.close()
    release_free_memory()  # the run's diagram and renderer, before the figures are drawn
    metrics = honest_metrics(run_metrics(run, scenario, mode=mode, potentials=potentials,
                                         controller=controller))
    metrics["base_placement"] = placement.to_dict()  # where the base is, and how it got there
    series = run_series(run, scenario, mode=mode, potentials=potentials)
    write_series(series, out)  # the figures' data: ivs-drake plot draws them again
    save_recording(meshcat, out / "replay.html")
    if not args.meshcat:  # its scene and recording, written: not held while figures are drawn
        meshcat = None
    from ..report.figures import save_figures  # matplotlib: not in memory during the run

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
