"""The paper's plots (Mezouar & Chaumette 2002, Fig. 5-7) of one run, as PNG, PDF or SVG.

Each panel is a ``plot_*(run, scenario, ax)`` drawing into a matplotlib Axes, each file a
``figure_*(run, scenario)`` returning a :class:`matplotlib.figure.Figure` (shown inline by
a notebook), and :func:`save_figures` writes every figure that makes sense for the run
(``<stem>.<format>``, format png, pdf or svg):

=================================  ===================================================
combined_panels                    the six panels of the paper's Fig. 7, lettered (a)-(f)
planned_image_trajectories         plan.s of every mark in the image (Fig. 5a/6a/7a)
followed_image_trajectories        the logged s over the run, the plan faint beneath
                                   (Fig. 7b)
distance_mark<M>_<PART>            one per guarded pair of the plan
                                   (``run.task.plan.guarded_pairs``): mark M to part
                                   PART's hull along the plan and the run, against
                                   d_min = xi (Fig. 6c/7c: mark 7 and P1)
image_error                        s - s* per coordinate vs time (Fig. 7d)
tracking_error                     s(t) - s*(t) per coordinate vs time (Fig. 7e)
camera_velocities                  v (cm/s) and w (deg/s) of T_c vs time (Fig. 7f)
desired_image                      the desired image s* (Fig. 5b): the taught rendered
                                   image, or synthetic disks
first_image, last_image            the rendered frames with s and s* overlaid (synthetic
                                   disks for runs without images)
=================================  ===================================================

Titles read as captions: the figure's says which scenario, law and outcome, the panel's
what is drawn. Mark numbers are placed clear of each other and of the other marks, with
a white halo. Plan figures need a plan (not classic IBVS); run figures need logged frames
(not a run refused before its loop). Figures are built with the Agg canvas, never through
pyplot: no display is needed and nothing is kept alive after saving.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.patheffects import withStroke

from ..scenario import Scenario
from ..servo.records import RunResult

DPI = 110
#: The file formats of :func:`save_figures` (pdf and svg: vector output).
FORMATS = ("png", "pdf", "svg")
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
_HALO = [withStroke(linewidth=2.5, foreground="white")]
#: The guarded pair of the paper's Fig. 6c/7c: mark 7 and plane 1.
PAPER_MARK_ID, PAPER_PART = 7, "P1"


def mark_colour(j: int):
    """A distinct colour for the mark of 0-based index j (dark tab20 hues, then light)."""
    return colormaps["tab20"]((2 * j) % 20 + (j // 10) % 2)


def has_plan(run: RunResult) -> bool:
    """The run has a planned path (at least two configurations) to draw."""
    return run.task is not None and len(run.task.plan.s) >= 2


def has_frames(run: RunResult) -> bool:
    """The run's loop logged at least one frame."""
    return len(run.log["t_s"]) > 0


# --- panels ---------------------------------------------------------------------------
def plot_image_trajectories(uv, scenario: Scenario, ax, *, s_goal=None, title: str = "",
                            planned=None):
    """Trajectories uv (K, n, 2) of the n marks in the image rectangle, v axis downwards;
    start: circle (with the mark's id, placed clear of the others), goal s_goal (n, 2)
    (default uv[-1]): cross; planned (K', n, 2), if given, drawn faintly beneath."""
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 3 or uv.shape[2] != 2 or len(uv) == 0:
        raise ValueError(f"uv must have shape (K, n, 2) with K >= 1, got {uv.shape}")
    goal = uv[-1] if s_goal is None else np.asarray(s_goal, dtype=float)
    W, H = scenario.camera.width_px, scenario.camera.height_px
    ax.add_patch(Rectangle((0, 0), W, H, fill=False, edgecolor="k", linewidth=1.5))
    if planned is not None:
        planned = np.asarray(planned, dtype=float)
        for j in range(planned.shape[1]):
            ax.plot(planned[:, j, 0], planned[:, j, 1], "-", color=mark_colour(j),
                    linewidth=3.0, alpha=0.25, solid_capstyle="round", zorder=1)
    for j in range(uv.shape[1]):
        colour = mark_colour(j)
        ax.plot(uv[:, j, 0], uv[:, j, 1], "-", color=colour, linewidth=1.2, zorder=2)
        ax.plot(*uv[0, j], "o", color=colour, markersize=6, markerfacecolor="none", zorder=3)
        ax.plot(*goal[j], "x", color=colour, markersize=7, markeredgewidth=1.8, zorder=3)
    finite = uv[np.all(np.isfinite(uv), axis=2)]
    lo = np.minimum(finite.min(axis=0, initial=0), [0, 0]) if finite.size else np.zeros(2)
    hi = np.maximum(finite.max(axis=0, initial=0), [W, H]) if finite.size else np.array([W, H])
    lo, hi = np.maximum(lo, [-W, -H]) - 10, np.minimum(hi, [2 * W, 2 * H]) + 10
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])  # v downwards, as in an image
    ax.set_aspect("equal")
    label_marks(ax, uv[0], scenario.mark_ids(), avoid=goal)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title)
    handles = [Line2D([], [], marker="o", color="grey", markerfacecolor="none",
                      linestyle="none", label="start"),
               Line2D([], [], marker="x", color="grey", linestyle="none", label="goal s*"),
               Rectangle((0, 0), 1, 1, fill=False, edgecolor="k", label="image border")]
    if planned is not None:
        handles.insert(0, Line2D([], [], color="grey", linewidth=3.0, alpha=0.25,
                                 label="planned"))
    ax.legend(handles=handles, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12),
              ncol=len(handles))


def label_marks(ax, uv, ids, *, colours=None, fontsize: float = 8.0, avoid=None) -> list:
    """Write each mark's id near its point uv (n, 2) (NaN: skipped) where it overlaps no
    other id and no other point (nor a point of avoid (m, 2)): the first free place of 8
    directions near the point, then of 16 further out, else the least crowded, with a
    leader line when moved far;
    a white halo keeps it legible over the curves. Call after the axes' limits are set
    (equal aspect). Returns the annotations."""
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
        colour = colours[j] if colours is not None else mark_colour(j)
        far = np.linalg.norm(best) > 9.0
        notes.append(ax.annotate(
            str(mark_id), uv[j], xytext=tuple(best), textcoords="offset points",
            ha="center", va="center", fontsize=fontsize, color=colour, fontweight="bold",
            path_effects=_HALO, zorder=5,
            arrowprops={"arrowstyle": "-", "color": colour, "linewidth": 0.6, "shrinkA": 0,
                            "shrinkB": 2} if far else None))
    return notes


def plot_planned_image_trajectories(run: RunResult, scenario: Scenario, ax):
    """plan.s, the planned image trajectories (Fig. 5a/6a/7a)."""
    plan = _plan(run)
    outcome = "" if plan.status == "converged" else f"; the plan: {plan.status}"
    plot_image_trajectories(plan.s, scenario, ax, s_goal=run.s_goal,
                            title=f"Planned image trajectories of the {plan.s.shape[1]} marks "
                                  f"({len(plan.s) - 1} steps{outcome})")


def plot_followed_image_trajectories(run: RunResult, scenario: Scenario, ax):
    """The measured features s over the run, the planned ones faint beneath (Fig. 7b)."""
    _frames(run)
    planned = run.task.plan.s if has_plan(run) else None
    plot_image_trajectories(run.log["s"], scenario, ax, s_goal=run.s_goal, planned=planned,
                            title="Image trajectories followed by the marks"
                                  + (" (planned: faint)" if planned is not None else ""))


def plot_mark_distance_plan(run: RunResult, scenario: Scenario, ax, *,
                            mark_id: int = PAPER_MARK_ID, part: str = PAPER_PART):
    """Distance of a guarded mark to its part's hull along the plan vs step (Fig. 6c/7c)."""
    plan = _plan(run)
    k = _pair_index(scenario.guarded_pair_names(plan.guarded_pairs), mark_id, part, scenario)
    d = plan.occlusion_distance_px[:, k]
    ax.plot(np.arange(len(d)), d, "b-", label=f"mark {mark_id} to {part}")
    _distance_axes(ax, scenario, "plan step",
                   f"Image distance of mark {mark_id} to part {part}, along the plan")


def plot_mark_distance_run(run: RunResult, scenario: Scenario, ax, *,
                           mark_id: int = PAPER_MARK_ID, part: str = PAPER_PART):
    """True distance of a guarded mark to its part's hull over the run vs time."""
    k = _pair_index(scenario.guarded_pair_names(), mark_id, part, scenario)
    _frames(run)
    d = np.asarray(run.log["occlusion_distance_px"], dtype=float)[:, k]
    ax.plot(run.log["t_s"], d, "b-", label=f"mark {mark_id} to {part}")
    _distance_axes(ax, scenario, "time (s)",
                   f"Image distance of mark {mark_id} to part {part}, along the run")


def plot_image_error(run: RunResult, scenario: Scenario, ax):
    """s - s* per coordinate vs time, s* the desired image (Fig. 7d)."""
    _frames(run)
    if run.s_goal is None:
        raise ValueError("run has no desired image s_goal")
    _coordinate_curves(ax, scenario, run.log["t_s"], run.log["s"] - run.s_goal,
                       "s - s* (px)", "Image error s - s* (u solid, v dashed)")


def plot_tracking_error(run: RunResult, scenario: Scenario, ax):
    """s(t) - s*(t) per coordinate vs time, s*(t) the tracked reference (Fig. 7e)."""
    _frames(run)
    _coordinate_curves(ax, scenario, run.log["t_s"], run.log["s"] - run.log["s_star"],
                       "s(t) - s*(t) (px)", "Tracking error s(t) - s*(t) (u solid, v dashed)")


def plot_camera_velocities(run: RunResult, scenario: Scenario, axes):
    """Commanded twist T_c = [v; w] in C vs time: v in cm/s on axes[0], w in deg/s on
    axes[1] (Fig. 7f)."""
    _frames(run)
    T_c, t = np.asarray(run.log["T_c"], dtype=float), run.log["t_s"]
    for ax, values, unit, name in ((axes[0], 100.0 * T_c[:, :3], "cm/s", "v"),
                                   (axes[1], np.degrees(T_c[:, 3:]), "deg/s", "\\omega")):
        for i, (axis, colour) in enumerate(zip("xyz", ("tab:red", "tab:green", "tab:blue"))):
            ax.plot(t, values[:, i], color=colour, label=f"${name}_{axis}$")
        ax.axhline(0.0, color="grey", linewidth=0.5)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"${name}$ ({unit})")
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
    axes[0].set_title("Translational velocity v of the camera, in its frame")
    axes[1].set_title("Rotational velocity $\\omega$ of the camera, in its frame")


def plot_camera_image(run: RunResult, scenario: Scenario, ax, *, which: str = "first",
                      disk_radius_px: float = 5.0):
    """The first or last camera image with the features s (crosses) and the desired s*
    (circles), or the desired image (``which="desired"``, the paper's Fig. 5b) with s*;
    runs without rendered images get a synthetic image: white disks of disk_radius_px at
    the features on black."""
    if which not in ("first", "last", "desired"):
        raise ValueError(f"which must be 'first', 'last' or 'desired', got {which!r}")
    W, H = scenario.camera.width_px, scenario.camera.height_px
    if which == "desired":
        if run.s_goal is None:
            raise ValueError("run has no desired image s_goal")
        s, when = np.asarray(run.s_goal, dtype=float), "taught at the desired pose"
    else:
        _frames(run)
        k = 0 if which == "first" else -1
        s = np.asarray(run.log["s"][k], dtype=float)
        when = f"t = {float(run.log['t_s'][k]):.2f} s"
    if run.images and which in run.images:
        image, kind = run.images[which], "rendered"
    else:
        image, kind = synthetic_image(s, W, H, disk_radius_px), "synthetic: ideal camera"
    ax.imshow(image, extent=(0, W, H, 0), cmap="gray", vmin=0, vmax=255,
              interpolation="nearest")
    if which != "desired":
        ax.plot(s[:, 0], s[:, 1], "+", color="red", markersize=9, markeredgewidth=1.2,
                label="features s")
    if run.s_goal is not None:
        ax.plot(run.s_goal[:, 0], run.s_goal[:, 1], "o", color="lime", markersize=8,
                markerfacecolor="none", label="desired s*")
    ax.set_xlim(0, W)
    ax.set_ylim(H, 0)
    ax.set_aspect("equal")
    label_marks(ax, s, scenario.mark_ids(), colours=["yellow"] * len(s), fontsize=7)
    for note in ax.texts:
        note.set_path_effects([withStroke(linewidth=2.0, foreground="black")])
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    name = {"first": "First camera image", "last": "Last camera image",
            "desired": "Desired image s*"}[which]
    ax.set_title(f"{name} ({kind}), {when}")
    ax.legend(fontsize=8, loc="lower right")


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


# --- figures ----------------------------------------------------------------------------
def figure_planned_image_trajectories(run, scenario) -> Figure:
    return _single(run, scenario, plot_planned_image_trajectories, (7.0, 5.6))


def figure_followed_image_trajectories(run, scenario) -> Figure:
    return _single(run, scenario, plot_followed_image_trajectories, (7.0, 5.6))


def figure_pair_distance(run, scenario, mark_id: int = PAPER_MARK_ID,
                         part: str = PAPER_PART) -> Figure:
    """A guarded pair's distance along the plan, and along the run when the loop ran and
    the ground truth records the pair (Fig. 6c/7c for mark 7 and P1)."""
    panels = [plot_mark_distance_plan]
    if has_frames(run) and (mark_id, part) in scenario.guarded_pair_names():
        panels.append(plot_mark_distance_run)
    fig, axes = _new_figure(run, scenario, len(panels), (7.0, 3.2 * len(panels) + 0.6))
    for plot, ax in zip(panels, axes):
        plot(run, scenario, ax, mark_id=mark_id, part=part)
    return fig


def figure_mark7_distance(run, scenario) -> Figure:
    """The paper's pair, mark 7 and plane P1 (Fig. 6c/7c)."""
    return figure_pair_distance(run, scenario, PAPER_MARK_ID, PAPER_PART)


def figure_image_error(run, scenario) -> Figure:
    return _single(run, scenario, plot_image_error, (7.5, 4.6))


def figure_tracking_error(run, scenario) -> Figure:
    return _single(run, scenario, plot_tracking_error, (7.5, 4.6))


def figure_camera_velocities(run, scenario) -> Figure:
    fig, axes = _new_figure(run, scenario, 2, (7.5, 6.6))
    plot_camera_velocities(run, scenario, axes)
    return fig


def figure_first_image(run, scenario) -> Figure:
    return _single(run, scenario, plot_camera_image, (7.0, 5.6))


def figure_last_image(run, scenario) -> Figure:
    return _single(run, scenario, lambda r, s, ax: plot_camera_image(r, s, ax, which="last"),
                   (7.0, 5.6))


def figure_desired_image(run, scenario) -> Figure:
    return _single(run, scenario,
                   lambda r, s, ax: plot_camera_image(r, s, ax, which="desired"), (7.0, 5.6))


def figure_combined_panels(run, scenario) -> Figure:
    """The six panels of the paper's Fig. 7 in one figure, lettered: (a) planned and (b)
    followed image trajectories, (c) the guarded pair's distance along the plan (mark 7 to
    P1 when guarded, else the pair that came closest), (d) image error, (e) tracking error,
    (f) camera velocities (v above, w below)."""
    _plan(run)
    _frames(run)
    fig = Figure(figsize=(13.0, 15.0), layout="constrained")
    FigureCanvasAgg(fig)
    fig.suptitle(run_caption(run, scenario), fontsize=12)
    grid = fig.add_gridspec(3, 2, height_ratios=(1.25, 1.0, 1.0))
    a, b = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    c, d, e = (fig.add_subplot(grid[i, j]) for i, j in ((1, 0), (1, 1), (2, 0)))
    f_grid = grid[2, 1].subgridspec(2, 1, hspace=0.05)
    f_v = fig.add_subplot(f_grid[0])
    f_w = fig.add_subplot(f_grid[1], sharex=f_v)
    plot_planned_image_trajectories(run, scenario, a)
    plot_followed_image_trajectories(run, scenario, b)
    pair = paper_pair(run, scenario)
    if pair is None:
        c.text(0.5, 0.5, "no guarded pair in this plan", ha="center", va="center",
               transform=c.transAxes)
        c.set_axis_off()
    else:
        plot_mark_distance_plan(run, scenario, c, mark_id=pair[0], part=pair[1])
    plot_image_error(run, scenario, d)
    plot_tracking_error(run, scenario, e)
    plot_camera_velocities(run, scenario, (f_v, f_w))
    f_v.set_xlabel("")
    f_v.tick_params(labelbottom=False)
    f_v.set_title("Camera velocity: v (top) and $\\omega$ (bottom), in its frame")
    f_w.set_title("")
    for letter, ax in zip("abcdef", (a, b, c, d, e, f_v)):  # the letter opens the caption
        caption = ax.get_title()
        ax.set_title("")
        ax.set_title(f"$\\mathbf{{({letter})}}$  {caption}", loc="left", fontsize=11)
    return fig


def guarded_pairs(run: RunResult, scenario: Scenario) -> list[tuple[int, str]]:
    """The plan's own guarded pairs (``run.task.plan.guarded_pairs``) as (mark id, part
    name); [] without a plan."""
    if not has_plan(run):
        return []
    return scenario.guarded_pair_names(run.task.plan.guarded_pairs)


def paper_pair(run: RunResult, scenario: Scenario) -> tuple[int, str] | None:
    """The pair of panel (c): mark 7 and P1 when the plan guards it (the paper's), else
    the plan's pair that came closest to its part; None without a guarded pair."""
    pairs = guarded_pairs(run, scenario)
    if not pairs:
        return None
    if (PAPER_MARK_ID, PAPER_PART) in pairs:
        return PAPER_MARK_ID, PAPER_PART
    d = np.asarray(run.task.plan.occlusion_distance_px, dtype=float)
    closest = np.nanmin(np.where(np.isfinite(d), d, np.inf), axis=0)
    return pairs[int(np.argmin(closest))]


def pair_stem(mark_id: int, part: str) -> str:
    """The file stem of a guarded pair's figure, e.g. ``distance_mark7_P1``."""
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(part))
    return f"distance_mark{mark_id}_{safe}"


#: file stem -> (figure function, does it apply to (run, scenario)?); the guarded pairs'
#: figures (one per pair, ``pair_stem``) follow followed_image_trajectories, as the group
#: "guarded_distances" of save_figures' ``only``.
FIGURES = {
    "combined_panels": (figure_combined_panels, lambda r, s: has_plan(r) and has_frames(r)),
    "planned_image_trajectories": (figure_planned_image_trajectories, lambda r, s: has_plan(r)),
    "followed_image_trajectories": (figure_followed_image_trajectories,
                                    lambda r, s: has_frames(r)),
    "image_error": (figure_image_error, lambda r, s: has_frames(r) and r.s_goal is not None),
    "tracking_error": (figure_tracking_error, lambda r, s: has_frames(r)),
    "camera_velocities": (figure_camera_velocities, lambda r, s: has_frames(r)),
    "desired_image": (figure_desired_image, lambda r, s: r.s_goal is not None and
                      (has_frames(r) or has_plan(r))),
    "first_image": (figure_first_image, lambda r, s: has_frames(r)),
    "last_image": (figure_last_image, lambda r, s: has_frames(r)),
}
PAIR_GROUP = "guarded_distances"


def figure_stems(run: RunResult, scenario: Scenario, only=None) -> list[tuple[str, object]]:
    """[(stem, make)] of every figure that applies to the run, in the order of
    :func:`save_figures` (make() builds the Figure)."""
    only = set(FIGURES) | {PAIR_GROUP} if only is None else set(only)
    unknown = only - set(FIGURES) - {PAIR_GROUP}
    if unknown:
        raise ValueError(f"only: unknown figures {sorted(unknown)}")
    stems = []
    for stem, (make, applies) in FIGURES.items():
        if stem in only and applies(run, scenario):
            stems.append((stem, lambda make=make: make(run, scenario)))
        if stem == "followed_image_trajectories" and PAIR_GROUP in only:
            stems += [(pair_stem(m, p), lambda m=m, p=p: figure_pair_distance(run, scenario, m, p))
                      for m, p in guarded_pairs(run, scenario)]
    return stems


def save_figures(run: RunResult, scenario: Scenario, out_dir, *, dpi: int = DPI,
                 fmt: str = "png", only=None) -> list[Path]:
    """Write every figure that applies to the run as out_dir/<stem>.<fmt> (FIGURES and one
    per guarded pair of the plan; ``only``: an iterable of stems of FIGURES and/or
    "guarded_distances" to restrict to); returns the paths written, in order.

    Args:
        dpi: resolution of PNG files and of the images inside PDF and SVG ones (> 0).
        fmt: "png", "pdf" or "svg" (the last two: vector output).
    """
    if fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {FORMATS}, got {fmt!r}")
    if not (isinstance(dpi, (int, np.integer)) and dpi > 0):
        raise ValueError(f"dpi must be an int > 0, got {dpi!r}")
    stems = figure_stems(run, scenario, only)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, make in stems:
        fig = make()
        path = out_dir / f"{stem}.{fmt}"
        fig.savefig(path, dpi=dpi, format=fmt)
        fig.clear()
        written.append(path)
    return written


def run_caption(run: RunResult, scenario: Scenario) -> str:
    """The figure's caption: scenario, law and outcome, e.g. "Scenario 'paper', planned
    law (both potentials): converged at t = 15.9 s (399 frames)"."""
    law = {"planned": "the planned law (paper sec. 5)", "pbvs": "PBVS"}.get(
        run.controller, f"classic IBVS ({run.controller.removeprefix('ibvs-')})")
    outcome = OUTCOMES.get(run.status, run.status)
    frames = len(run.log["t_s"])
    when = (f" at t = {float(run.log['t_s'][-1]):.1f} s ({frames} frames)" if frames
            else " before moving")
    return f"Scenario '{scenario.name}', {law}: {outcome}{when}"


# --- helpers ----------------------------------------------------------------------------
def _new_figure(run, scenario, nrows: int, figsize):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    fig.suptitle(run_caption(run, scenario), fontsize=10)
    return fig, fig.subplots(nrows, 1, squeeze=False)[:, 0]


def _single(run, scenario, plot, figsize) -> Figure:
    fig, axes = _new_figure(run, scenario, 1, figsize)
    plot(run, scenario, axes[0])
    return fig


def _plan(run):
    if not has_plan(run):
        raise ValueError("run has no planned path (classic IBVS, or no plan was made)")
    return run.task.plan


def _frames(run):
    if not has_frames(run):
        raise ValueError(f"run has no logged frame (status {run.status}: refused before its loop)")


def _pair_index(pairs: list, mark_id: int, part: str, scenario: Scenario) -> int:
    if (mark_id, part) not in pairs:
        raise ValueError(f"(mark {mark_id}, {part!r}) is not a guarded pair of {scenario.name!r}")
    return pairs.index((mark_id, part))


def _distance_axes(ax, scenario, xlabel: str, title: str):
    xi = scenario.planner.xi_px
    ax.axhline(xi, color="r", linestyle="--", label=f"$d_{{min}} = \\xi$ = {xi:g} px")
    ax.axhline(0.0, color="k", linewidth=0.6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("distance to hull (px)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)


def _coordinate_curves(ax, scenario, t_s, e, ylabel: str, title: str):
    """e (F, n, 2): u solid, v dashed, one colour per mark."""
    e = np.asarray(e, dtype=float)
    ids = scenario.mark_ids()
    for j in range(e.shape[1]):
        ax.plot(t_s, e[:, j, 0], "-", color=mark_colour(j), linewidth=1.0)
        ax.plot(t_s, e[:, j, 1], "--", color=mark_colour(j), linewidth=1.0)
    handles = [Line2D([], [], color=mark_colour(j), label=str(i)) for j, i in enumerate(ids)]
    handles += [Line2D([], [], color="k", linestyle="-", label="u"),
                Line2D([], [], color="k", linestyle="--", label="v")]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              title="mark", title_fontsize=7)
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
