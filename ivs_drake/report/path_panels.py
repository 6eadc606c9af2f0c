"""The camera's path in space, in the target frame T, from a run's
:class:`~ivs_drake.report.timeseries.RunSeries`: a 3D view and its projections on T's
coordinate planes (the top views), for one run or several (:mod:`.compare`).
"""

from __future__ import annotations

import numpy as np

from .image_panels import accepts_run, colours_of, require_frames
from .style import mark_legend
from .timeseries import pose_columns

#: The top views: (horizontal axis, vertical axis) of the target frame's coordinates.
TOP_VIEWS = ((0, 1), (0, 2))


def camera_positions(series) -> np.ndarray:
    """(F, 3) the camera centre p_TC in the target frame (m)."""
    return series.stack(pose_columns("TC")[:3])


def draw_target(ax, series, *, dims=(0, 1, 2)) -> None:
    """The marks (dots in their parts' colours) and the desired camera position (a black
    cross) on a 3D axes (dims of 3) or a 2D one (dims of 2), in centimetres."""
    p_TM = 100.0 * series.arrays["p_TM_m"]
    p_TD = 100.0 * series.arrays["X_TD"][:3, 3]
    colours = colours_of(series)
    shading = {"depthshade": False} if len(dims) == 3 else {}
    ax.scatter(*(p_TM[:, d] for d in dims), c=colours, s=12, **shading)
    ax.plot(*([p_TD[d]] for d in dims), "kx", markersize=8, markeredgewidth=1.8,
            label="desired pose")


@accepts_run
def plot_camera_path(series, ax, *, legend: bool = True) -> list:
    """The camera centre's path in T (cm) on a 3D axes: followed (solid), planned (dashed;
    the planned poses placed with the estimate of d*), from the start (circle) to the
    desired pose (cross), the marks as dots in their parts' colours. Returns the legend's
    handles (drawn beside the axes when ``legend``)."""
    require_frames(series)
    p = 100.0 * camera_positions(series)
    ax.plot(*p.T, color="tab:blue", linewidth=1.5, label="followed")
    if "plan_p_TC_m" in series.arrays:
        ax.plot(*(100.0 * series.arrays["plan_p_TC_m"]).T, color="tab:orange", linestyle="--",
                linewidth=1.2, label="planned")
    ax.plot(*([x] for x in p[0]), "o", color="tab:blue", markerfacecolor="none", label="start")
    draw_target(ax, series)
    equal_3d(ax, np.vstack([p, 100.0 * series.arrays["p_TM_m"]]))
    for setter, axis in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), "xyz"):
        setter(f"{axis} (cm)")
    ax.set_title("Camera path in the target frame T")
    info = series.info
    handles, _ = ax.get_legend_handles_labels()
    handles += mark_legend(series.mark_ids, info["mark_parts"], info["part_names"],
                           colours_of(series), len(series.mark_ids))
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.05, 1.0))
    return handles


@accepts_run
def plot_camera_path_top(series, ax, dims=TOP_VIEWS[0]):
    """The followed and planned paths of :func:`plot_camera_path` projected on the plane of
    T's coordinates ``dims`` (e.g. (0, 1): x right, y up), equal scales."""
    require_frames(series)
    p = 100.0 * camera_positions(series)
    ax.plot(p[:, dims[0]], p[:, dims[1]], color="tab:blue", linewidth=1.5)
    if "plan_p_TC_m" in series.arrays:
        planned = 100.0 * series.arrays["plan_p_TC_m"]
        ax.plot(planned[:, dims[0]], planned[:, dims[1]], color="tab:orange", linestyle="--",
                linewidth=1.2)
    ax.plot(p[0, dims[0]], p[0, dims[1]], "o", color="tab:blue", markerfacecolor="none")
    draw_target(ax, series, dims=dims)
    top_view_axes(ax, dims)


def top_view_axes(ax, dims) -> None:
    """Labels, equal scales and grid of a top view of T's coordinates ``dims``."""
    names = "xyz"
    ax.set_xlabel(f"{names[dims[0]]} (cm)")
    ax.set_ylabel(f"{names[dims[1]]} (cm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.set_title(f"Top view: the {names[dims[0]]}{names[dims[1]]} plane of T")


def equal_3d(ax, points) -> None:
    """Equal scales on a 3D axes showing ``points`` (N, 3)."""
    points = np.asarray(points, dtype=float)
    points = points[np.all(np.isfinite(points), axis=1)]
    if not len(points):
        return
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float((hi - lo).max()) / 2.0, 1e-3) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.85)  # room for the labels in its box
