"""``ivs-drake preview``: the two images and every check a run makes before moving
(:func:`ivs_drake.drake.preview.preview_task`), written to --out."""

from __future__ import annotations

from pathlib import Path

from ..progress import StatusLine
from ..terminal import print_line
from .common import (
    PREVIEW_BYTES,
    check_rendered,
    drake_scenario,
    folder_name,
    staged_results,
    with_options,
)
from .errors import EXIT_FAILED, EXIT_OK


def preview_command(args) -> int:
    """``preview``: the scenario rendered (--renderer in its fields), the preview written to
    --out, one line per check; exit code 0 when a run could start, 3 when not."""
    scenario = with_options(drake_scenario(args.scenario),  # the preview renders
                            {"mode": "rendered", "renderer": args.renderer})
    check_rendered(scenario, None)
    out = args.out or Path("out") / f"{folder_name(scenario.name)}-preview"

    from ..drake.preview import preview_task
    from ..report.preview_figures import write_preview

    with staged_results(out, "preview.json", overwrite=args.overwrite,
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
