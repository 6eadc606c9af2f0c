"""The figures of one run (the paper's Fig. 5-7 and more), as PNG, PDF and/or SVG.

Every figure is drawn from the run's :class:`~ivs_drake.report.timeseries.RunSeries` (the
data ``ivs-drake run`` writes: timeseries.npz and run_data.npz), so ``ivs-drake run`` and
``ivs-drake plot RUN_DIR`` draw the same figures. Each panel is a ``plot_*(series, ax)``
(:mod:`.image_panels`, :mod:`.curve_panels`, :mod:`.path_panels`), each file a
``figure_*(series, size=None)`` returning a :class:`matplotlib.figure.Figure` (shown inline
by a notebook; ``size`` a :class:`.style.FigureSize`); both also take ``(run, scenario)``,
a RunResult and its Scenario. :func:`save_figures` writes every figure that applies to the
run (``<stem>.<format>``):

=================================  ===================================================
combined_panels                    the six panels of the paper's Fig. 7, lettered (a)-(f)
planned_image_trajectories         the plan's s of every mark (Fig. 5a/6a/7a), its stage
followed_image_trajectories        the logged s over the run, the plan faint beneath
                                   (Fig. 7b)
distance_mark<M>_<PART>            one per guarded pair of the plan: mark M to part
                                   PART's hull along the plan and the run, against
                                   d_min = xi (Fig. 6c/7c: mark 7 and P1)
image_error                        s - s* per coordinate vs time (Fig. 7d)
tracking_error                     s(t) - s*(t) per coordinate vs time (Fig. 7e)
camera_velocities                  v (cm/s) and w (deg/s) of T_c vs time (Fig. 7f)
camera_pose                        p_DC (cm) and theta*u of R_DC (deg) vs time
camera_path                        the camera centre's path in T: 3D and two top views
joint_trajectories                 q (rad) and q in its limits vs time (Drake runs)
condition_number                   cond(L_p) at s(t) and at s*(t) vs time
desired_image                      the desired image s* (Fig. 5b): the taught rendered
                                   image, or synthetic disks
first_image, last_image            the rendered frames with s and s* overlaid (synthetic
                                   disks for runs without images)
=================================  ===================================================

Titles read as captions: the figure's says which scenario, law, outcome and the plan's
stage (stage one: the potential field; or the global stage), the panel's what is drawn.
The marks are coloured by part, a shade per mark; where a panel draws many curves its
legend names the parts. Sizes, fonts (TrueType in PDF) and files: :mod:`.style`. Figures
are built with the Agg canvas, never through pyplot: no display is needed and nothing is
kept alive after saving.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..memory import release_free_memory
from . import style
from .curve_panels import (
    PAPER_MARK_ID,
    PAPER_PART,
    plot_camera_pose,
    plot_camera_velocities,
    plot_condition_number,
    plot_image_error,
    plot_joint_trajectories,
    plot_mark_distance_plan,
    plot_mark_distance_run,
    plot_tracking_error,
)
from .image_panels import (  # noqa: F401 (the panels, for notebooks)
    STAGES,
    accepts_run,
    label_marks,
    plot_camera_image,
    plot_followed_image_trajectories,
    plot_image_trajectories,
    plot_planned_image_trajectories,
    require_frames,
    require_plan,
    stage_text,
    synthetic_image,
)
from .path_panels import TOP_VIEWS, plot_camera_path, plot_camera_path_top
from .timeseries import JOINTS, RunSeries

DPI = 110
FORMATS = style.FORMATS
#: What each run status means, for the captions.
OUTCOMES = {
    "converged": "converged", "fov_exit": "stopped: a mark left the image",
    "border_margin": "refused: a planned mark enters the border margin",
    "occluded": "stopped: a mark was hidden by the object",
    "feature_lost": "stopped: a mark was lost", "local_minimum": "the plan stalled",
    "unreachable": "refused: unreachable", "joint_limit": "stopped at a joint limit",
    "collision": "stopped: the arm came too close to something",
    "diverged": "diverged", "timeout": "timed out",
    "reconstruction_failed": "the reconstruction failed",
    "reconstruction_ambiguous": "the planar reconstruction was ambiguous",
}


def figure(default_in, narrow_in=None, tall: bool = False):
    """Make ``build(series, fig, ...)`` a figure function ``f(series, ..., size=None)``
    (also ``f(run, scenario, ...)``): a constrained-layout Figure of its own size
    ``default_in`` (w, h inches, or a function of the series and the arguments giving
    it) or ``size``'s (narrow_in, tall: :meth:`.style.FigureSize.inches`),
    captioned by :func:`run_caption`, made under :func:`.style.rc`, its titles wrapped."""

    def decorate(build):
        @functools.wraps(build)
        @accepts_run
        def make(series, *args, size: style.FigureSize | None = None, **kwargs):
            size = size or style.FigureSize()
            own = default_in(series, *args, **kwargs) if callable(default_in) else default_in
            with style.rc(size):
                fig = style.new_figure(size.inches(own, narrow_in, tall),
                                       run_caption(series, short=size.journal))
                build(series, fig, *args, **kwargs)
                style.wrap_titles(fig)
            return fig

        return make

    return decorate


def _rows(fig, n: int, **kwargs):
    return fig.subplots(n, 1, squeeze=False, **kwargs)[:, 0]


@figure((7.0, 5.6))
def figure_planned_image_trajectories(series, fig):
    plot_planned_image_trajectories(series, _rows(fig, 1)[0])


@figure((7.0, 5.6))
def figure_followed_image_trajectories(series, fig):
    plot_followed_image_trajectories(series, _rows(fig, 1)[0])


def _pair_panels(series, mark_id, part) -> list:
    panels = [plot_mark_distance_plan]
    if series.has_frames and (mark_id, part) in series.pairs("run"):
        panels.append(plot_mark_distance_run)
    return panels


@figure(lambda series, mark_id=PAPER_MARK_ID, part=PAPER_PART:
        (7.0, 3.2 * len(_pair_panels(series, mark_id, part)) + 0.6))
def figure_pair_distance(series, fig, mark_id: int = PAPER_MARK_ID, part: str = PAPER_PART):
    """A guarded pair's distance along the plan, and along the run when the loop ran and
    the ground truth records the pair (Fig. 6c/7c for mark 7 and P1)."""
    panels = _pair_panels(series, mark_id, part)
    for plot, ax in zip(panels, _rows(fig, len(panels))):
        plot(series, ax, mark_id=mark_id, part=part)


def figure_mark7_distance(run, *args, size=None) -> Figure:
    """The paper's pair, mark 7 and plane P1 (Fig. 6c/7c)."""
    return figure_pair_distance(run, *args, PAPER_MARK_ID, PAPER_PART, size=size)


@figure((7.5, 4.6))
def figure_image_error(series, fig):
    plot_image_error(series, _rows(fig, 1)[0])


@figure((7.5, 4.6))
def figure_tracking_error(series, fig):
    plot_tracking_error(series, _rows(fig, 1)[0])


@figure((7.5, 6.6))
def figure_camera_velocities(series, fig):
    plot_camera_velocities(series, _rows(fig, 2, sharex=True))


@figure((7.5, 6.6))
def figure_camera_pose(series, fig):
    plot_camera_pose(series, _rows(fig, 2, sharex=True))


@figure((9.0, 5.0), narrow_in=(3.5, 5.2))
def figure_camera_path(series, fig):
    """The 3D path on the left, the two top views (:data:`.path_panels.TOP_VIEWS`) on the
    right (narrow: the 3D path above, the top views below it); the legend beneath."""
    if _narrow(fig):
        grid = fig.add_gridspec(2, 2, height_ratios=(1.5, 1.0))
        path, tops = grid[0, :], (grid[1, 0], grid[1, 1])
    else:
        grid = fig.add_gridspec(2, 2, width_ratios=(1.4, 1.0))
        path, tops = grid[:, 0], (grid[0, 1], grid[1, 1])
    handles = plot_camera_path(series, fig.add_subplot(path, projection="3d"), legend=False)
    for cell, dims in zip(tops, TOP_VIEWS):
        plot_camera_path_top(series, fig.add_subplot(cell), dims)
    fig.legend(handles=handles, loc="outside lower center", ncol=3 if _narrow(fig) else 4)


def _narrow(fig) -> bool:
    return fig.get_figwidth() < style.NARROW_IN


@figure((7.5, 6.6))
def figure_joint_trajectories(series, fig):
    plot_joint_trajectories(series, _rows(fig, 2, sharex=True))


@figure((7.5, 4.2))
def figure_condition_number(series, fig):
    plot_condition_number(series, _rows(fig, 1)[0])


@figure((7.0, 5.6))
def figure_first_image(series, fig):
    plot_camera_image(series, _rows(fig, 1)[0], which="first")


@figure((7.0, 5.6))
def figure_last_image(series, fig):
    plot_camera_image(series, _rows(fig, 1)[0], which="last")


@figure((7.0, 5.6))
def figure_desired_image(series, fig):
    plot_camera_image(series, _rows(fig, 1)[0], which="desired")


@figure((13.0, 15.0), narrow_in=(3.5, 9.0), tall=True)
def figure_combined_panels(series, fig):
    """The six panels of the paper's Fig. 7 in one figure, lettered: (a) planned and (b)
    followed image trajectories, (c) the guarded pair's distance along the plan (mark 7 to
    P1 when guarded, else the pair that came closest), (d) image error, (e) tracking error,
    (f) camera velocities (v above, w below); in 3 rows of 2 (narrow: 6 rows)."""
    require_plan(series)
    require_frames(series)
    if _narrow(fig):
        grid = fig.add_gridspec(7, 1, height_ratios=(2.1, 2.1, 1.0, 1.0, 1.0, 0.75, 0.75))
        cells = [grid[i, 0] for i in range(7)]
    else:
        grid = fig.add_gridspec(3, 2, height_ratios=(1.25, 1.0, 1.0))
        cells = [grid[i, j] for i in range(3) for j in range(2)]
        cells[5:] = cells[5].subgridspec(2, 1, hspace=0.05)
    a, b, c, d, e, f_v = (fig.add_subplot(cell) for cell in cells[:6])
    f_w = fig.add_subplot(cells[6], sharex=f_v)
    plot_planned_image_trajectories(series, a)
    plot_followed_image_trajectories(series, b)
    pair = paper_pair(series)
    if pair is None:
        c.text(0.5, 0.5, "no guarded pair in this plan", ha="center", va="center",
               transform=c.transAxes)
        c.set_axis_off()
    else:
        plot_mark_distance_plan(series, c, mark_id=pair[0], part=pair[1])
    plot_image_error(series, d)
    plot_tracking_error(series, e)
    plot_camera_velocities(series, (f_v, f_w))
    f_v.set_xlabel("")
    f_v.tick_params(labelbottom=False)
    f_v.set_title("Camera velocity: v (top) and $\\omega$ (bottom), in its frame")
    f_w.set_title("")
    for letter, ax in zip("abcdef", (a, b, c, d, e, f_v)):  # the letter opens the caption
        caption = ax.get_title()
        ax.set_title("")
        ax.set_title(f"$\\mathbf{{({letter})}}$  {caption}", loc="left")


def paper_pair(series: RunSeries) -> tuple[int, str] | None:
    """The pair of panel (c): mark 7 and P1 when the plan guards it (the paper's), else
    the plan's pair that came closest to its part; None without a guarded pair."""
    pairs = series.pairs("plan") if series.has_plan else []
    if not pairs:
        return None
    if (PAPER_MARK_ID, PAPER_PART) in pairs:
        return PAPER_MARK_ID, PAPER_PART
    d = np.asarray(series.arrays["plan_occlusion_distance_px"], dtype=float)
    closest = np.nanmin(np.where(np.isfinite(d), d, np.inf), axis=0)
    return pairs[int(np.argmin(closest))]


def pair_stem(mark_id: int, part: str) -> str:
    """The file stem of a guarded pair's figure, e.g. ``distance_mark7_P1``."""
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(part))
    return f"distance_mark{mark_id}_{safe}"


def _joints(series) -> bool:
    return series.has_frames and all(name in series.columns for name in JOINTS)


#: file stem -> (figure function, does it apply to the series?); the guarded pairs'
#: figures (one per pair of the plan, ``pair_stem``) follow followed_image_trajectories,
#: as the group "guarded_distances" of save_figures' ``only``.
FIGURES = {
    "combined_panels": (figure_combined_panels, lambda s: s.has_plan and s.has_frames),
    "planned_image_trajectories": (figure_planned_image_trajectories, lambda s: s.has_plan),
    "followed_image_trajectories": (figure_followed_image_trajectories,
                                    lambda s: s.has_frames),
    "image_error": (figure_image_error, lambda s: s.has_frames and s.s_goal is not None),
    "tracking_error": (figure_tracking_error, lambda s: s.has_frames),
    "camera_velocities": (figure_camera_velocities, lambda s: s.has_frames),
    "camera_pose": (figure_camera_pose, lambda s: s.has_frames),
    "camera_path": (figure_camera_path, lambda s: s.has_frames),
    "joint_trajectories": (figure_joint_trajectories, _joints),
    "condition_number": (figure_condition_number, lambda s: s.has_frames),
    "desired_image": (figure_desired_image, lambda s: s.s_goal is not None and
                      (s.has_frames or s.has_plan)),
    "first_image": (figure_first_image, lambda s: s.has_frames),
    "last_image": (figure_last_image, lambda s: s.has_frames),
}
PAIR_GROUP = "guarded_distances"


def figure_stems(series: RunSeries, only=None, size=None) -> list[tuple[str, object]]:
    """[(stem, make)] of every figure that applies to the run, in the order of
    :func:`save_figures` (make() builds the Figure at ``size``)."""
    only = set(FIGURES) | {PAIR_GROUP} if only is None else set(only)
    unknown = only - set(FIGURES) - {PAIR_GROUP}
    if unknown:
        raise ValueError(f"only: unknown figures {sorted(unknown)}")
    stems = []
    for stem, (make, applies) in FIGURES.items():
        if stem in only and applies(series):
            stems.append((stem, lambda make=make: make(series, size=size)))
        if stem == "followed_image_trajectories" and PAIR_GROUP in only and series.has_plan:
            stems += [(pair_stem(m, p),
                       lambda m=m, p=p: figure_pair_distance(series, m, p, size=size))
                      for m, p in series.pairs("plan")]
    return stems


@accepts_run
def save_figures(series: RunSeries, out_dir, *, formats=("png",), dpi: int = DPI,
                 size: style.FigureSize | str | None = None, only=None,
                 fmt: str | None = None) -> list[Path]:
    """Write every figure that applies to the run as out_dir/<stem>.<format> (FIGURES and
    one per guarded pair of the plan; ``only``: an iterable of stems of FIGURES and/or
    "guarded_distances" to restrict to); returns the paths written, in order (each
    figure in every format). Also ``save_figures(run, scenario, out_dir, ...)``.

    Args:
        formats: of :data:`FORMATS` (pdf and svg: vector output), a tuple or a comma
            list; ``fmt``: one format (the same as ``formats=(fmt,)``).
        dpi: resolution of PNG files and of the images inside PDF and SVG ones (> 0).
        size: a :class:`.style.FigureSize` or its text ("column", "page", "WxH"; None:
            each figure's own size).
    """
    if fmt is not None:
        if fmt not in FORMATS:
            raise ValueError(f"fmt must be one of {FORMATS}, got {fmt!r}")
        formats = (fmt,)
    formats = style.parse_formats(formats)
    if not (isinstance(dpi, (int, np.integer)) and dpi > 0):
        raise ValueError(f"dpi must be an int > 0, got {dpi!r}")
    if not isinstance(size, style.FigureSize):
        size = style.parse_figure_size(size)
    stems = figure_stems(series, only, size)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    release_free_memory()  # e.g. a finished run's renderer: the figures' buffers not on top
    for stem, make in stems:
        fig = make()
        written += style.save_figure(fig, out_dir, stem, formats, dpi)
        fig.clear()
        del fig
        release_free_memory()  # a figure's reference cycles and buffers, before the next
    return written


def run_caption(series: RunSeries, short: bool = False) -> str:
    """The figure's caption: scenario, law, outcome and the plan's stage, e.g. "Scenario
    'paper', the planned law (paper sec. 5): converged at t = 15.9 s (399 frames); plan:
    stage one"; ``short`` (journal sizes): "'paper', planned: converged at t = 15.9 s;
    stage one"."""
    info = series.info
    outcome = OUTCOMES.get(info["status"], info["status"])
    frames = series.frames
    when = f" at t = {float(series.t_s[-1]):.1f} s" if frames else " before moving"
    stage = stage_text(series) if info["plan"] else ""
    if short:
        return f"'{info['scenario']}', {info['controller']}: {outcome}{when}" + (
            f"; {stage}" if stage else "")
    when += f" ({frames} frames)" if frames else ""
    return (f"Scenario '{info['scenario']}', {info['law_caption']}: {outcome}{when}"
            + (f"; plan: {stage}" if stage else ""))
