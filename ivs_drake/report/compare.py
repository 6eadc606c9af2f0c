"""``ivs-drake compare RUN_DIR RUN_DIR...``: several runs overlaid, from the data each run
wrote (:mod:`.timeseries`): one colour and one legend entry per run, labelled by its
folder's name and its controller.

=====================  =============================================================
compare_image_error    the RMS image error |s - s*| over the marks found vs time (log
                       scale)
compare_camera_path    the camera centre's path in the target frame T: 3D and the top
                       views (:data:`.path_panels.TOP_VIEWS`), the desired pose (cross)
compare_velocities     the camera's speeds |v| (cm/s) and |w| (deg/s) vs time
=====================  =============================================================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import style
from .path_panels import TOP_VIEWS, camera_positions, equal_3d, top_view_axes
from .timeseries import TWIST, RunSeries, SeriesError, read_run_folder


def run_labels(folders, series: list[RunSeries]) -> list[str]:
    """Each run's label, "FOLDER (CONTROLLER)"; the parent folder is added to names that
    would be the same."""
    names = [Path(folder).resolve().name for folder in folders]
    if len(set(names)) < len(names):
        names = [f"{Path(f).resolve().parent.name}/{Path(f).resolve().name}" for f in folders]
    return [f"{name} ({s.info['controller']})" for name, s in zip(names, series)]


def compare_runs(folders, out, *, formats=("png",), dpi: int = 110, size=None) -> list[Path]:
    """Write the comparison figures of the runs in ``folders`` into ``out`` (created);
    returns the paths. SeriesError naming a folder that holds no readable run, or when
    no run has a frame to draw."""
    folders = [Path(folder) for folder in folders]
    series = [read_run_folder(folder) for folder in folders]
    if not any(s.has_frames for s in series):
        raise SeriesError(f"{', '.join(map(str, folders))}: no run has a frame to compare "
                          "(every one was refused before moving)")
    labels = run_labels(folders, series)
    if not isinstance(size, style.FigureSize):
        size = style.parse_figure_size(size)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, draw, own, narrow in FIGURES:
        with style.rc(size):
            fig = style.new_figure(size.inches(own, narrow), caption(series))
            draw(fig, series, labels)
            style.wrap_titles(fig)
        written += style.save_figure(fig, out, stem, style.parse_formats(formats), dpi)
        fig.clear()
    return written


def caption(series: list[RunSeries]) -> str:
    """The figures' caption: how many runs, of which scenarios."""
    scenarios = list(dict.fromkeys(f"'{s.info['scenario']}'" for s in series))
    return (f"{len(series)} runs of the scenario{'s' if len(scenarios) > 1 else ''} "
            f"{', '.join(scenarios)}")


def _colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(k % cmap.N) for k in range(n)]


def draw_image_error(fig, series, labels) -> None:
    ax = fig.subplots()
    for s, label, colour in zip(series, labels, _colours(len(series))):
        if s.has_frames:
            ax.plot(s.t_s, s.columns["error_rms_px"], color=colour, label=label)
    values = np.concatenate([s.columns["error_rms_px"] for s in series])
    if np.any(np.isfinite(values) & (values > 0)):
        ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("RMS of |s - s*| (px)")
    ax.set_title("Image error: RMS over the marks found of |s - s*|")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))


def draw_camera_path(fig, series, labels) -> None:
    narrow = fig.get_figwidth() < style.NARROW_IN
    grid = fig.add_gridspec(2, 2, **({"height_ratios": (1.5, 1.0)} if narrow
                                     else {"width_ratios": (1.4, 1.0)}))
    ax3 = fig.add_subplot(grid[0, :] if narrow else grid[:, 0], projection="3d")
    tops = [fig.add_subplot(cell) for cell in ((grid[1, 0], grid[1, 1]) if narrow
                                               else (grid[0, 1], grid[1, 1]))]
    points = []
    for s, label, colour in zip(series, labels, _colours(len(series))):
        if not s.has_frames:
            continue
        p, p_TD = 100.0 * camera_positions(s), 100.0 * s.arrays["X_TD"][:3, 3]
        points += [p, p_TD[None]]
        ax3.plot(*p.T, color=colour, label=label)
        ax3.plot(*([x] for x in p_TD), "x", color=colour, markersize=7)
        for ax, dims in zip(tops, TOP_VIEWS):
            ax.plot(p[:, dims[0]], p[:, dims[1]], color=colour)
            ax.plot(p_TD[dims[0]], p_TD[dims[1]], "x", color=colour, markersize=7)
            ax.plot(p[0, dims[0]], p[0, dims[1]], "o", color=colour, markerfacecolor="none")
    equal_3d(ax3, np.vstack(points))
    for setter, axis in zip((ax3.set_xlabel, ax3.set_ylabel, ax3.set_zlabel), "xyz"):
        setter(f"{axis} (cm)")
    ax3.set_title("Camera paths in the target frame T (x: the desired poses)")
    for ax, dims in zip(tops, TOP_VIEWS):
        top_view_axes(ax, dims)
    handles, _ = ax3.get_legend_handles_labels()
    fig.legend(handles=handles, loc="outside lower center", ncol=1 if narrow else 2)


def draw_velocities(fig, series, labels) -> None:
    axes = fig.subplots(2, 1, sharex=True)
    for s, label, colour in zip(series, labels, _colours(len(series))):
        if not s.has_frames:
            continue
        T_c = s.stack(TWIST)
        axes[0].plot(s.t_s, 100.0 * np.linalg.norm(T_c[:, :3], axis=1), color=colour,
                     label=label)
        axes[1].plot(s.t_s, np.degrees(np.linalg.norm(T_c[:, 3:], axis=1)), color=colour)
    for ax, name, unit in ((axes[0], "|v|", "cm/s"), (axes[1], "$|\\omega|$", "deg/s")):
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(alpha=0.3)
    axes[0].set_title("Translational speed |v| of the camera")
    axes[1].set_title("Rotational speed $|\\omega|$ of the camera")
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))


#: (file stem, draw(fig, series, labels), own size (in), narrow size (in)).
FIGURES = (
    ("compare_image_error", draw_image_error, (7.5, 4.2), None),
    ("compare_camera_path", draw_camera_path, (9.0, 5.0), (3.5, 5.6)),
    ("compare_velocities", draw_velocities, (7.5, 6.0), None),
)
