"""The panels of curves over time or along the plan (the paper's Fig. 6c, 7c-7f, and the
camera pose, the joints and the conditioning of the interaction matrix), from a run's
:class:`~ivs_drake.report.timeseries.RunSeries`.

Each ``plot_*(series, ax)`` (or ``axes``) draws into matplotlib Axes; they may be called
as ``plot_*(run, scenario, ax)`` too (:func:`.image_panels.accepts_run`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.lines import Line2D

from .image_panels import accepts_run, colours_of, require_frames, require_plan
from .style import finite_range, mark_legend
from .timeseries import JOINTS, TWIST, pair_column, pose_columns

#: The guarded pair of the paper's Fig. 6c/7c: mark 7 and plane 1.
PAPER_MARK_ID, PAPER_PART = 7, "P1"
_XYZ = (("x", "tab:red"), ("y", "tab:green"), ("z", "tab:blue"))
_JOINT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _pair(series, which: str, mark_id: int, part: str) -> None:
    if (mark_id, part) not in series.pairs(which):
        raise ValueError(f"(mark {mark_id}, {part!r}) is not a guarded pair of "
                         f"{series.info['scenario']!r}")


@accepts_run
def plot_mark_distance_plan(series, ax, *, mark_id: int = PAPER_MARK_ID,
                            part: str = PAPER_PART):
    """Distance of a guarded mark to its part's hull along the plan vs step (Fig. 6c/7c)."""
    require_plan(series)
    _pair(series, "plan", mark_id, part)
    d = series.plan_distance(mark_id, part)
    ax.plot(np.arange(len(d)), d, "b-", label=f"mark {mark_id} to {part}")
    _distance_axes(ax, series, "plan step",
                   f"Image distance of mark {mark_id} to part {part}, along the plan")


@accepts_run
def plot_mark_distance_run(series, ax, *, mark_id: int = PAPER_MARK_ID,
                           part: str = PAPER_PART):
    """True distance of a guarded mark to its part's hull over the run vs time."""
    require_frames(series)
    _pair(series, "run", mark_id, part)
    ax.plot(series.t_s, series.columns[pair_column(mark_id, part)], "b-",
            label=f"mark {mark_id} to {part}")
    _distance_axes(ax, series, "time (s)",
                   f"Image distance of mark {mark_id} to part {part}, along the run")


@accepts_run
def plot_image_error(series, ax):
    """s - s* per coordinate vs time, s* the desired image (Fig. 7d)."""
    require_frames(series)
    if series.s_goal is None:
        raise ValueError("run has no desired image s_goal")
    _coordinate_curves(ax, series, series.points() - series.s_goal, "s - s* (px)",
                       "Image error s - s* (u solid, v dashed)")
    mark_close_frames(series, ax)


def mark_close_frames(series, ax) -> None:
    """Shade the frames where the arm came within the workcell's planning clearance of
    something (the time series' clearance_m, Drake runs), with a legend entry."""
    if "clearance_m" not in series.columns:
        return
    close = series.columns["clearance_m"] < series.info.get("planning_clearance_m", 0.0)
    if not close.any():
        return
    t, period = series.t_s, series.info["period_s"]
    for k in np.flatnonzero(close):
        ax.axvspan(t[k] - period / 2, t[k] + period / 2, color="0.8", lw=0, zorder=0,
                   label="arm within the planning clearance" if k == np.argmax(close)
                   else None)
    ax.legend(loc="best", fontsize="small")


@accepts_run
def plot_tracking_error(series, ax):
    """s(t) - s*(t) per coordinate vs time, s*(t) the tracked reference (Fig. 7e)."""
    require_frames(series)
    from .timeseries import REFERENCE

    _coordinate_curves(ax, series, series.points() - series.points(REFERENCE),
                       "s(t) - s*(t) (px)", "Tracking error s(t) - s*(t) (u solid, v dashed)")


@accepts_run
def plot_camera_velocities(series, axes):
    """Commanded twist T_c = [v; w] in C vs time: v in cm/s on axes[0], w in deg/s on
    axes[1] (Fig. 7f)."""
    require_frames(series)
    T_c, t = series.stack(TWIST), series.t_s
    for ax, values, unit, name in ((axes[0], 100.0 * T_c[:, :3], "cm/s", "v"),
                                   (axes[1], np.degrees(T_c[:, 3:]), "deg/s", "\\omega")):
        _xyz_curves(ax, t, values, name, unit)
    axes[0].set_title("Translational velocity v of the camera, in its frame")
    axes[1].set_title("Rotational velocity $\\omega$ of the camera, in its frame")


@accepts_run
def plot_camera_pose(series, axes):
    """The camera pose relative to the TRUE desired pose D vs time: the position p_DC in cm
    on axes[0], theta*u of R_DC in degrees on axes[1] (both go to zero at convergence)."""
    require_frames(series)
    pose, t = series.stack(pose_columns("DC")), series.t_s
    _xyz_curves(axes[0], t, 100.0 * pose[:, :3], "p_{DC}", "cm")
    _xyz_curves(axes[1], t, np.degrees(pose[:, 3:]), "\\theta u", "deg")
    axes[0].set_title("Camera position $p_{DC}$ in the desired camera frame D")
    axes[1].set_title("Camera rotation $\\theta u$ of $R_{DC}$")


@accepts_run
def plot_joint_trajectories(series, axes):
    """The arm's joint positions vs time: q (rad) on axes[0]; on axes[1] each joint's
    place in its range, (q - q_min) / (q_max - q_min) (0 and 1: the limits; dotted: where
    the joints stop, robot.joint_limit_margin_rad inside)."""
    require_frames(series)
    q, t = series.stack(JOINTS), series.t_s
    if q is None:
        raise ValueError("run has no joint record (the ideal loop has no arm)")
    limits = series.arrays.get("joint_limits_rad")
    for i in range(6):
        axes[0].plot(t, q[:, i], color=_JOINT_COLOURS[i], label=f"$q_{i + 1}$")
    axes[0].set_ylabel("q (rad)")
    axes[0].set_title("Joint positions q of the arm")
    axes[1].set_title("Joint positions in their ranges (0, 1: the limits)")
    if limits is not None:
        q_min, q_max = limits
        for i in range(6):
            axes[1].plot(t, (q[:, i] - q_min[i]) / (q_max[i] - q_min[i]),
                         color=_JOINT_COLOURS[i], label=f"$q_{i + 1}$")
        for level in (0.0, 1.0):
            axes[1].axhline(level, color="k", linewidth=1.0)
        margin = series.info.get("joint_limit_margin_rad")
        if margin:
            widths = q_max - q_min
            for i in range(6):
                for level in (margin / widths[i], 1.0 - margin / widths[i]):
                    axes[1].axhline(level, color=_JOINT_COLOURS[i], linestyle=":",
                                    linewidth=0.7)
        axes[1].set_ylim(-0.05, 1.05)
    axes[1].set_ylabel("place in the range")
    for ax in axes:
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))


@accepts_run
def plot_condition_number(series, ax):
    """The condition number of the pixel interaction matrix L_p (eq. 20) vs time: at the
    features s(t) with their true depths (``cond_L``), and, for a law that tracks a plan,
    at the reference s*(t) with Z = rho*(t) d*_est, the model the law inverts
    (``cond_L_star``); on a log scale when they span more than a decade."""
    require_frames(series)
    t = series.t_s
    ax.plot(t, series.columns["cond_L"], color="tab:blue",
            label="$L_p(s(t), Z(t))$, true depths")
    star = series.columns["cond_L_star"]
    if np.isfinite(star).any():
        ax.plot(t, star, color="tab:orange", linestyle="--",
                label="$L_p(s^*(t), \\rho^*(t)\\, \\hat d^*)$, the law's")
    span = finite_range(np.concatenate([series.columns["cond_L"], star]), pad=0.0)
    if span is not None and span[0] > 0 and span[1] > 10.0 * span[0]:
        ax.set_yscale("log")  # more than a decade
    ax.set_xlabel("time (s)")
    ax.set_ylabel("condition number")
    ax.set_title("Condition number of the interaction matrix $L_p$")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best")


def _xyz_curves(ax, t, values, symbol: str, unit: str) -> None:
    """values (F, 3): x red, y green, z blue, labelled ``symbol`` (math) with the axis as
    subscript (after a comma when it has one), in ``unit``."""
    for i, (axis, colour) in enumerate(_XYZ):
        if symbol.endswith("}"):
            label = f"${symbol[:-1]},{axis}}}$"
        elif "\\" in symbol and " " in symbol:
            label = f"$({symbol})_{axis}$"
        else:
            label = f"${symbol}_{axis}$"
        ax.plot(t, values[:, i], color=colour, label=label)
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"${symbol}$ ({unit})")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)


def _distance_axes(ax, series, xlabel: str, title: str):
    xi = series.info["xi_px"]
    ax.axhline(xi, color="r", linestyle="--", label=f"$d_{{min}} = \\xi$ = {xi:g} px")
    ax.axhline(0.0, color="k", linewidth=0.6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("distance to hull (px)")
    ax.set_title(title)
    ax.legend(loc="best")
    ax.grid(alpha=0.3)


def _coordinate_curves(ax, series, e, ylabel: str, title: str):
    """e (F, n, 2): u solid, v dashed, one colour per mark (its part's hue); the legend
    names the parts when many curves are drawn, the marks otherwise."""
    e, t = np.asarray(e, dtype=float), series.t_s
    colours = colours_of(series)
    for j in range(e.shape[1]):
        ax.plot(t, e[:, j, 0], "-", color=colours[j], linewidth=1.0)
        ax.plot(t, e[:, j, 1], "--", color=colours[j], linewidth=1.0)
    handles = mark_legend(series.mark_ids, series.info["mark_parts"],
                          series.info["part_names"], colours, 2 * e.shape[1])
    handles += [Line2D([], [], color="k", linestyle="-", label="u"),
                Line2D([], [], color="k", linestyle="--", label="v")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.axhline(0.0, color="grey", linewidth=0.5)
    span = finite_range(e)
    if span is not None:
        ax.set_ylim(*span)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
