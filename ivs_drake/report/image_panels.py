"""The panels drawn in the image plane (the paper's Fig. 5a/5b, 6a, 7a/7b), from a run's
:class:`~ivs_drake.report.timeseries.RunSeries`.

Each ``plot_*(series, ax)`` draws into a matplotlib Axes; :func:`accepts_run` lets them be
called as ``plot_*(run, scenario, ax)`` too, with a RunResult and its Scenario.
"""

from __future__ import annotations

import functools

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.patheffects import withStroke

from .banded_image import draw_image
from .style import mark_colours, mark_legend
from .timeseries import RunSeries, run_series

_HALO = [withStroke(linewidth=2.5, foreground="white")]
#: How the plan's stage is named in titles and captions.
STAGES = {"potential_field": "stage one", "global": "global stage"}


def accepts_run(function):
    """Let ``function(series, ...)`` be called as ``function(run, scenario, ...)`` too."""

    @functools.wraps(function)
    def wrapper(run, *args, **kwargs):
        if not isinstance(run, RunSeries):
            if not args:
                raise TypeError(f"{function.__name__}: a RunResult needs its Scenario")
            scenario, *args = args
            run = run_series(run, scenario)
        return function(run, *args, **kwargs)

    return wrapper


def colours_of(series: RunSeries) -> list:
    """The marks' colours (:func:`.style.mark_colours`)."""
    return mark_colours(series.info["mark_parts"], series.info["part_names"])


def require_plan(series: RunSeries) -> None:
    if not series.has_plan:
        raise ValueError("run has no planned path (a law that tracks no plan, or no plan "
                         "was made)")


def require_frames(series: RunSeries) -> None:
    if not series.has_frames:
        raise ValueError(f"run has no logged frame (status {series.info['status']}: refused "
                         "before its loop)")


def plot_image_trajectories(uv, series: RunSeries, ax, *, s_goal=None, title: str = "",
                            planned=None):
    """Trajectories uv (K, n, 2) of the n marks in the image rectangle, v axis downwards;
    start: circle (with the mark's id, placed clear of the others), goal s_goal (n, 2)
    (default uv[-1]): cross; planned (K', n, 2), if given, drawn faintly beneath. The
    marks' colours are their parts' (:func:`colours_of`), named in the legend."""
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 3 or uv.shape[2] != 2 or len(uv) == 0:
        raise ValueError(f"uv must have shape (K, n, 2) with K >= 1, got {uv.shape}")
    goal = uv[-1] if s_goal is None else np.asarray(s_goal, dtype=float)
    info = series.info
    W, H = info["width_px"], info["height_px"]
    colours = colours_of(series)
    ax.add_patch(Rectangle((0, 0), W, H, fill=False, edgecolor="k", linewidth=1.5))
    if planned is not None:
        planned = np.asarray(planned, dtype=float)
        for j in range(planned.shape[1]):
            ax.plot(planned[:, j, 0], planned[:, j, 1], "-", color=colours[j],
                    linewidth=3.0, alpha=0.25, solid_capstyle="round", zorder=1)
    for j in range(uv.shape[1]):
        ax.plot(uv[:, j, 0], uv[:, j, 1], "-", color=colours[j], linewidth=1.2, zorder=2)
        ax.plot(*uv[0, j], "o", color=colours[j], markersize=5, markerfacecolor="none",
                zorder=3)
        ax.plot(*goal[j], "x", color=colours[j], markersize=6, markeredgewidth=1.6, zorder=3)
    finite = uv[np.all(np.isfinite(uv), axis=2)]
    lo = np.minimum(finite.min(axis=0, initial=0), [0, 0]) if finite.size else np.zeros(2)
    hi = np.maximum(finite.max(axis=0, initial=0), [W, H]) if finite.size else np.array([W, H])
    lo, hi = np.maximum(lo, [-W, -H]) - 10, np.minimum(hi, [2 * W, 2 * H]) + 10
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])  # v downwards, as in an image
    ax.set_aspect("equal")
    label_marks(ax, uv[0], series.mark_ids, colours=colours, avoid=goal)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title)
    handles = mark_legend(series.mark_ids, info["mark_parts"], info["part_names"], colours,
                          uv.shape[1])
    handles += [Line2D([], [], marker="o", color="grey", markerfacecolor="none",
                       linestyle="none", label="start"),
                Line2D([], [], marker="x", color="grey", linestyle="none", label="goal s*")]
    if planned is not None:
        handles.append(Line2D([], [], color="grey", linewidth=3.0, alpha=0.25,
                              label="planned"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0))


def label_marks(ax, uv, ids, *, colours, fontsize: float | None = None, avoid=None) -> list:
    """Write each mark's id near its point uv (n, 2) (NaN: skipped) where it overlaps no
    other id and no other point (nor a point of avoid (m, 2)): the first free place of 8
    directions near the point, then of 16 further out, else the least crowded, with a
    leader line when moved far; a white halo keeps it legible over the curves; fontsize
    default: the legend's. Call after the axes' limits are set (equal aspect). Returns the
    annotations."""
    from matplotlib import rcParams
    from matplotlib.font_manager import FontProperties

    fontsize = fontsize or FontProperties(size=rcParams["legend.fontsize"]).get_size_in_points()
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    fig = ax.figure
    box = ax.get_position()
    width_pt = max(box.width * fig.get_figwidth() * 72.0, 1.0)
    x0, x1 = ax.get_xlim()
    per_pt = abs(x1 - x0) / width_pt  # data units per point (equal aspect)
    y_sign = -1.0 if ax.yaxis_inverted() else 1.0
    points = uv / per_pt * [1.0, y_sign]  # in points, y upwards on the page
    others = points[np.all(np.isfinite(points), axis=1)]
    if avoid is not None:
        avoid = np.asarray(avoid, dtype=float).reshape(-1, 2) / per_pt * [1.0, y_sign]
        others = np.vstack([others, avoid[np.all(np.isfinite(avoid), axis=1)]])
    angles = np.radians([45, -45, 135, -135, 0, 180, 90, -90, 22.5, -22.5, 157.5, -157.5,
                         67.5, -67.5, 112.5, -112.5])
    candidates = [r * np.array([np.cos(a), np.sin(a)]) for r in (8.0, 14.0, 21.0, 30.0, 40.0,
                                                                  52.0, 66.0)
                  for a in angles[:8 if r < 20 else 16]]
    placed, notes = [], []
    sep_label, sep_point = 1.4 * fontsize, 0.9 * fontsize
    for j, mark_id in enumerate(ids):
        if not np.all(np.isfinite(points[j])):
            continue
        best, best_score = candidates[0], -np.inf
        for offset in candidates:
            centre = points[j] + offset
            d_label = min((np.linalg.norm(centre - q) for q in placed), default=np.inf)
            d_point = np.linalg.norm(others - centre, axis=1).min() if len(others) else np.inf
            score = min(d_label / sep_label, d_point / sep_point)
            if score >= 1.0:
                best, best_score = offset, score
                break
            if score > best_score:
                best, best_score = offset, score
        placed.append(points[j] + best)
        colour = colours[j]
        far = np.linalg.norm(best) > 9.0
        notes.append(ax.annotate(
            str(mark_id), uv[j], xytext=tuple(best), textcoords="offset points",
            ha="center", va="center", fontsize=fontsize, color=colour, fontweight="bold",
            path_effects=_HALO, zorder=5, annotation_clip=True,
            arrowprops={"arrowstyle": "-", "color": colour, "linewidth": 0.6, "shrinkA": 0,
                        "shrinkB": 2} if far else None))
    return notes


def stage_text(series: RunSeries) -> str:
    """How the plan was made, for titles: "stage one" or "global stage (stage one:
    local_minimum)"; "" without a plan."""
    plan = series.info["plan"]
    if not plan:
        return ""
    text = STAGES.get(plan["stage"], plan["stage"])
    if plan["stage"] == "global" and plan.get("stage_one_status"):
        text += f" (stage one: {plan['stage_one_status']})"
    return text


@accepts_run
def plot_planned_image_trajectories(series: RunSeries, ax):
    """The planned image trajectories (Fig. 5a/6a/7a), the plan's stage in the title."""
    require_plan(series)
    plan_s, plan = series.arrays["plan_s_px"], series.info["plan"]
    outcome = "" if plan["status"] == "converged" else f"; the plan: {plan['status']}"
    plot_image_trajectories(plan_s, series, ax, s_goal=series.s_goal,
                            title=f"Planned image trajectories of the {plan_s.shape[1]} marks "
                                  f"({len(plan_s) - 1} steps, {stage_text(series)}{outcome})")


@accepts_run
def plot_followed_image_trajectories(series: RunSeries, ax):
    """The measured features s over the run, the planned ones faint beneath (Fig. 7b)."""
    require_frames(series)
    planned = series.arrays["plan_s_px"] if series.has_plan else None
    plot_image_trajectories(series.points(), series, ax, s_goal=series.s_goal, planned=planned,
                            title="Image trajectories followed by the marks"
                                  + (" (planned: faint)" if planned is not None else ""))


@accepts_run
def plot_camera_image(series: RunSeries, ax, *, which: str = "first",
                      disk_radius_px: float = 5.0):
    """The first or last camera image with the features s (crosses) and the desired s*
    (circles), or the desired image (``which="desired"``, the paper's Fig. 5b) with s*;
    runs without rendered images get a synthetic image: white disks of disk_radius_px at
    the features on black."""
    if which not in ("first", "last", "desired"):
        raise ValueError(f"which must be 'first', 'last' or 'desired', got {which!r}")
    W, H = series.info["width_px"], series.info["height_px"]
    s_goal = series.s_goal
    if which == "desired":
        if s_goal is None:
            raise ValueError("run has no desired image s_goal")
        s, when = s_goal, "taught at the desired pose"
    else:
        require_frames(series)
        k = 0 if which == "first" else -1
        s = series.points()[k]
        when = f"t = {float(series.t_s[k]):.2f} s"
    image = series.arrays.get(f"image_{which}")
    kind = "rendered"
    if image is None:
        image, kind = synthetic_image(s, W, H, disk_radius_px), "synthetic: ideal camera"
    draw_image(ax, image, W, H, cmap="gray", vmin=0, vmax=255)
    if which != "desired":
        ax.plot(s[:, 0], s[:, 1], "+", color="red", markersize=8, markeredgewidth=1.2,
                label="features s")
    if s_goal is not None:
        ax.plot(s_goal[:, 0], s_goal[:, 1], "o", color="lime", markersize=7,
                markerfacecolor="none", label="desired s*")
    label_marks(ax, s, series.mark_ids, colours=["yellow"] * len(s))
    for note in ax.texts:
        note.set_path_effects([withStroke(linewidth=2.0, foreground="black")])
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    name = {"first": "First camera image", "last": "Last camera image",
            "desired": "Desired image s*"}[which]
    ax.set_title(f"{name} ({kind}), {when}")
    ax.legend(loc="lower right")


def synthetic_image(uv, width_px: int, height_px: int, disk_radius_px: float) -> np.ndarray:
    """(H, W) uint8 image: 255 within disk_radius_px of a feature uv (n, 2), else 0
    (pixel centres at index + 0.5; NaN features are skipped)."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    uv = uv[np.all(np.isfinite(uv), axis=1)]
    u, v = np.meshgrid(np.arange(width_px) + 0.5, np.arange(height_px) + 0.5)
    image = np.zeros((height_px, width_px), dtype=np.uint8)
    for cu, cv in uv:
        image[(u - cu) ** 2 + (v - cv) ** 2 <= disk_radius_px**2] = 255
    return image
