"""The paper's plots (Mezouar & Chaumette 2002, Fig. 5-7) of one run, as PNG files.

Each panel is a ``plot_*(run, scenario, ax)`` drawing into a matplotlib Axes, each file a
``figure_*(run, scenario)`` returning a :class:`matplotlib.figure.Figure` (shown inline by
a notebook), and :func:`save_figures` writes every figure that makes sense for the run:

=================================  ===================================================
planned_image_trajectories.png     plan.s of every mark in the image (Fig. 5a/6a/7a)
followed_image_trajectories.png    the logged s over the run (Fig. 7b)
mark7_distance.png                 mark 7 to plane P1 along the plan and the run,
                                   against d_min = xi (Fig. 6c/7c)
image_error.png                    s - s* per coordinate vs time (Fig. 7d)
tracking_error.png                 s(t) - s*(t) per coordinate vs time (Fig. 7e)
camera_velocities.png              v (cm/s) and w (deg/s) of T_c vs time (Fig. 7f)
first_image.png, last_image.png    the rendered frames with s and s* overlaid (synthetic
                                   disks for runs without images)
=================================  ===================================================

Plan figures need a plan (not classic IBVS); run figures need logged frames (not a run
refused before its loop). Figures are built with the Agg canvas, never through pyplot:
no display is needed and nothing is kept alive after saving.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from ..results import RunResult
from ..scenario import Scenario

DPI = 110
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
def plot_image_trajectories(uv, scenario: Scenario, ax, *, s_goal=None, title: str = ""):
    """Trajectories uv (K, n, 2) of the n marks in the image rectangle, v axis downwards;
    start: circle (with the mark's id), goal s_goal (n, 2) (default uv[-1]): cross."""
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 3 or uv.shape[2] != 2 or len(uv) == 0:
        raise ValueError(f"uv must have shape (K, n, 2) with K >= 1, got {uv.shape}")
    goal = uv[-1] if s_goal is None else np.asarray(s_goal, dtype=float)
    W, H = scenario.camera.width_px, scenario.camera.height_px
    ax.add_patch(Rectangle((0, 0), W, H, fill=False, edgecolor="k", linewidth=1.5))
    for j, mark_id in enumerate(scenario.mark_ids()):
        colour = mark_colour(j)
        ax.plot(uv[:, j, 0], uv[:, j, 1], "-", color=colour, linewidth=1.2)
        ax.plot(*uv[0, j], "o", color=colour, markersize=6, markerfacecolor="none")
        ax.plot(*goal[j], "x", color=colour, markersize=7, markeredgewidth=1.8)
        ax.annotate(str(mark_id), uv[0, j], xytext=(4, 4), textcoords="offset points",
                    fontsize=8, color=colour, fontweight="bold")
    finite = uv[np.all(np.isfinite(uv), axis=2)]
    lo = np.minimum(finite.min(axis=0, initial=0), [0, 0]) if finite.size else np.zeros(2)
    hi = np.maximum(finite.max(axis=0, initial=0), [W, H]) if finite.size else np.array([W, H])
    lo, hi = np.maximum(lo, [-W, -H]) - 10, np.minimum(hi, [2 * W, 2 * H]) + 10
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])  # v downwards, as in an image
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title)
    ax.legend(handles=[Line2D([], [], marker="o", color="grey", markerfacecolor="none",
                              linestyle="none", label="start"),
                       Line2D([], [], marker="x", color="grey", linestyle="none",
                              label="goal s*"),
                       Rectangle((0, 0), 1, 1, fill=False, edgecolor="k", label="image border")],
              fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)


def plot_planned_image_trajectories(run: RunResult, scenario: Scenario, ax):
    """plan.s, the planned image trajectories (Fig. 5a/6a/7a)."""
    plan = _plan(run)
    plot_image_trajectories(plan.s, scenario, ax, s_goal=run.s_goal,
                            title=f"Planned image trajectories ({len(plan.s) - 1} steps, "
                                  f"plan {plan.status})")


def plot_followed_image_trajectories(run: RunResult, scenario: Scenario, ax):
    """The measured features s over the run (Fig. 7b)."""
    _frames(run)
    plot_image_trajectories(run.log["s"], scenario, ax, s_goal=run.s_goal,
                            title=f"Followed image trajectories (run {run.status})")


def plot_mark_distance_plan(run: RunResult, scenario: Scenario, ax, *,
                            mark_id: int = PAPER_MARK_ID, part: str = PAPER_PART):
    """Distance of a guarded mark to its part's hull along the plan vs step (Fig. 6c/7c)."""
    plan = _plan(run)
    k = _pair_index(scenario.guarded_pair_names(plan.guarded_pairs), mark_id, part, scenario)
    d = plan.occlusion_distance_px[:, k]
    ax.plot(np.arange(len(d)), d, "b-", label=f"mark {mark_id} to {part}")
    _distance_axes(ax, scenario, "plan step", f"Mark {mark_id} to plane {part}, along the plan")


def plot_mark_distance_run(run: RunResult, scenario: Scenario, ax, *,
                           mark_id: int = PAPER_MARK_ID, part: str = PAPER_PART):
    """True distance of a guarded mark to its part's hull over the run vs time."""
    k = _pair_index(scenario.guarded_pair_names(), mark_id, part, scenario)
    _frames(run)
    d = np.asarray(run.log["occlusion_distance_px"], dtype=float)[:, k]
    ax.plot(run.log["t_s"], d, "b-", label=f"mark {mark_id} to {part}")
    _distance_axes(ax, scenario, "time (s)", f"Mark {mark_id} to plane {part}, along the run")


def plot_image_error(run: RunResult, scenario: Scenario, ax):
    """s - s* per coordinate vs time, s* the desired image (Fig. 7d)."""
    _frames(run)
    if run.s_goal is None:
        raise ValueError("run has no desired image s_goal")
    _coordinate_curves(ax, scenario, run.log["t_s"], run.log["s"] - run.s_goal,
                       "s - s* (px)", "Image error")


def plot_tracking_error(run: RunResult, scenario: Scenario, ax):
    """s(t) - s*(t) per coordinate vs time, s*(t) the tracked reference (Fig. 7e)."""
    _frames(run)
    _coordinate_curves(ax, scenario, run.log["t_s"], run.log["s"] - run.log["s_star"],
                       "s(t) - s*(t) (px)", "Tracking error")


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
    axes[0].set_title("Camera velocity (translation, in C)")
    axes[1].set_title("Camera velocity (rotation, in C)")


def plot_camera_image(run: RunResult, scenario: Scenario, ax, *, which: str = "first",
                      disk_radius_px: float = 5.0):
    """The first or last camera image with the features s (crosses) and the desired s*
    (circles); runs without rendered images get a synthetic image: white disks of
    disk_radius_px at the features on black."""
    if which not in ("first", "last"):
        raise ValueError(f"which must be 'first' or 'last', got {which!r}")
    _frames(run)
    k = 0 if which == "first" else -1
    s, t = np.asarray(run.log["s"][k], dtype=float), float(run.log["t_s"][k])
    W, H = scenario.camera.width_px, scenario.camera.height_px
    if run.images and which in run.images:
        image, kind = run.images[which], "rendered"
    else:
        image, kind = synthetic_image(s, W, H, disk_radius_px), "synthetic: ideal camera"
    ax.imshow(image, extent=(0, W, H, 0), cmap="gray", vmin=0, vmax=255,
              interpolation="nearest")
    ax.plot(s[:, 0], s[:, 1], "+", color="red", markersize=9, markeredgewidth=1.2,
            label="features s")
    if run.s_goal is not None:
        ax.plot(run.s_goal[:, 0], run.s_goal[:, 1], "o", color="lime", markersize=8,
                markerfacecolor="none", label="desired s*")
    for j, mark_id in enumerate(scenario.mark_ids()):
        if np.all(np.isfinite(s[j])):
            ax.annotate(str(mark_id), s[j], xytext=(5, -9), textcoords="offset points",
                        fontsize=7, color="yellow")
    ax.set_xlim(0, W)
    ax.set_ylim(H, 0)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(f"{which.capitalize()} image ({kind}), t = {t:.2f} s")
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


def figure_mark7_distance(run, scenario) -> Figure:
    """Plan panel, and the run panel when the loop ran (Fig. 6c/7c)."""
    panels = [plot_mark_distance_plan] + ([plot_mark_distance_run] if has_frames(run) else [])
    fig, axes = _new_figure(run, scenario, len(panels), (7.0, 3.2 * len(panels) + 0.6))
    for plot, ax in zip(panels, axes):
        plot(run, scenario, ax)
    return fig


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


def _mark7_guarded(run, scenario) -> bool:
    pair = (PAPER_MARK_ID, PAPER_PART)
    return (has_plan(run) and pair in scenario.guarded_pair_names()
            and pair in scenario.guarded_pair_names(run.task.plan.guarded_pairs))


#: file stem -> (figure function, does it apply to (run, scenario)?)
FIGURES = {
    "planned_image_trajectories": (figure_planned_image_trajectories, lambda r, s: has_plan(r)),
    "followed_image_trajectories": (figure_followed_image_trajectories,
                                    lambda r, s: has_frames(r)),
    "mark7_distance": (figure_mark7_distance, _mark7_guarded),
    "image_error": (figure_image_error, lambda r, s: has_frames(r) and r.s_goal is not None),
    "tracking_error": (figure_tracking_error, lambda r, s: has_frames(r)),
    "camera_velocities": (figure_camera_velocities, lambda r, s: has_frames(r)),
    "first_image": (figure_first_image, lambda r, s: has_frames(r)),
    "last_image": (figure_last_image, lambda r, s: has_frames(r)),
}


def save_figures(run: RunResult, scenario: Scenario, out_dir, *, dpi: int = DPI,
                 only=None) -> list[Path]:
    """Write every figure of FIGURES that applies to the run as out_dir/<stem>.png
    (``only``: an iterable of stems to restrict to); returns the paths written, in
    FIGURES order."""
    only = set(FIGURES) if only is None else set(only)
    if only - set(FIGURES):
        raise ValueError(f"only: unknown figures {sorted(only - set(FIGURES))}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, (make, applies) in FIGURES.items():
        if stem not in only or not applies(run, scenario):
            continue
        fig = make(run, scenario)
        path = out_dir / f"{stem}.png"
        fig.savefig(path, dpi=dpi)
        fig.clear()
        written.append(path)
    return written


# --- helpers ----------------------------------------------------------------------------
def _new_figure(run, scenario, nrows: int, figsize):
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    fig.suptitle(f"{scenario.name}: {run.controller}, {run.status}", fontsize=10)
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
