"""The preview's figures (:func:`ivs_drake.drake.preview.preview_task`): each rendered
image with the marks found and the planned image trajectories, the scene in 3D, and the
preview's folder (:func:`write_preview`: the PNGs and preview.json). Importing it imports no
pydrake (the preview it draws comes from the Drake layer)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..core.camera import project
from ..core.pose import invert_pose, transform_points
from ..scenario import Scenario
from ..servo.true_camera import TrueCamera
from .banded_image import draw_image

if TYPE_CHECKING:
    from ..drake.preview import Preview


def figure_camera_view(scenario: Scenario, preview: Preview, which: str) -> Figure:
    """The rendered image ``which`` ("initial" or "desired") with the marks found (crosses,
    numbered; a red ring where a mark was not found) and the plates outlined and named."""
    image, uv, found = preview.images[which], preview.features[which], preview.found[which]
    W, H = scenario.camera.width_px, scenario.camera.height_px
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_image(ax, image, W, H)
    X_TC = (scenario.X_TC_initial() if which == "initial" else scenario.X_TD()) \
        @ scenario.X_CC_true()
    X_CT, K = invert_pose(X_TC), scenario.true_intrinsics().K
    for name, (vertices, _) in zip(scenario.part_names(), scenario.plates()):
        p_C = transform_points(X_CT, vertices)
        if (p_C[:, 2] <= 0).any():
            continue
        outline = project(p_C, K)
        closed = np.vstack([outline, outline[:1]])
        ax.plot(closed[:, 0], closed[:, 1], "-", color="deepskyblue", linewidth=1.0)
        centre = outline.mean(axis=0)
        ax.annotate(name, centre, color="deepskyblue", fontsize=10, fontweight="bold",
                    ha="center", va="center")
    expected = TrueCamera(scenario).view(scenario.X_TC_initial() if which == "initial"
                                         else scenario.X_TD()).uv
    for j, mark_id in enumerate(scenario.mark_ids()):
        if found[j]:
            ax.plot(*uv[j], "+", color="red", markersize=10, markeredgewidth=1.3)
            ax.annotate(str(mark_id), uv[j], xytext=(5, -9), textcoords="offset points",
                        fontsize=8, color="yellow")
        elif np.isfinite(expected[j]).all():
            ax.plot(*expected[j], "o", color="red", markersize=12, markerfacecolor="none")
            ax.annotate(f"{mark_id} not found", expected[j], xytext=(7, 7),
                        textcoords="offset points", fontsize=8, color="red")
    plan = preview.task.plan if preview.task is not None else None
    if plan is not None and plan.ok and len(plan.s) > 1:  # the planned image trajectories
        for j, part in enumerate(scenario.mark_part_index()):
            ax.plot(plan.s[:, j, 0], plan.s[:, j, 1], "-", linewidth=1.0, alpha=0.9,
                    color=f"C{part % 10}",
                    label=f"planned, {scenario.part_names()[part]}"
                    if j == int(np.flatnonzero(scenario.mark_part_index() == part)[0]) else None)
        ax.legend(loc="lower right", fontsize=7)
    ax.set_xlim(0, W)
    ax.set_ylim(H, 0)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    count = f"{int(found.sum())}/{len(found)} marks found"
    ax.set_title(f"{scenario.name}: the {which} image (true camera, rendered), {count}")
    return fig


def figure_scene(scenario: Scenario, preview: Preview) -> Figure:
    """A 3D snapshot in the target frame T: the plates, the marks, the workcell's obstacles
    (their centres), the initial and desired cameras as frustums, and the planned camera
    path placed with the d* estimate from the desired pose (when a plan reached the goal)."""
    from ..drake.visualization import frustum_segments

    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    for name, (vertices, _) in zip(scenario.part_names(), scenario.plates()):
        closed = np.vstack([vertices, vertices[:1]])
        ax.plot(*closed.T, "-", color="0.3")
        ax.text(*vertices.mean(axis=0), name, fontsize=8)
    ax.scatter(*scenario.p_TM().T, s=8, color="k")
    K, W, H = scenario.camera.intrinsics().K, scenario.camera.width_px, scenario.camera.height_px
    for label, X_TC, colour in (("initial", scenario.X_TC_initial(), "tab:red"),
                                ("desired", scenario.X_TD(), "tab:green")):
        start, end = (transform_points(X_TC, p.T) for p in frustum_segments(K, W, H, 0.08))
        for k, (a, b) in enumerate(zip(start, end, strict=True)):
            ax.plot(*np.stack([a, b]).T, "-", color=colour, linewidth=0.8,
                    label=f"{label} camera" if k == 0 else None)
    X_TW = invert_pose(scenario.X_WT())
    for primitive in scenario.workcell.primitives(X_TW):
        if primitive.name != "table":
            ax.scatter(*primitive.X_FO[:3, 3], s=40, marker="s", color="tab:brown")
            ax.text(*primitive.X_FO[:3, 3], primitive.name, fontsize=7, color="tab:brown")
    plan = preview.task.plan if preview.task is not None else None
    if plan is not None and plan.ok and len(plan.Y) > 1:
        from ..core.pose import planned_camera_poses

        X_TC = planned_camera_poses(scenario.X_TD(), plan.Y, scenario.d_star_estimate_m)
        ax.plot(*X_TC[:, :3, 3].T, "-", color="tab:blue", label="planned camera path")
    ax.set_xlabel("x_T (m)")
    ax.set_ylabel("y_T (m)")
    ax.set_zlabel("z_T (m)")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(f"{scenario.name}: the scene in the target frame T")
    return fig


def write_preview(scenario: Scenario, preview: Preview, out_dir) -> dict:
    """Write the two images and the 3D scene (PNG) and preview.json to out_dir; returns
    {kind: path}."""
    from ..drake.preview import FILES

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {kind: out / name for kind, name in FILES.items()}
    for which in ("initial", "desired"):
        figure_camera_view(scenario, preview, which).savefig(paths[which], dpi=110)
    figure_scene(scenario, preview).savefig(paths["scene"], dpi=110)
    partial = out / (FILES["report"] + ".partial")
    partial.write_text(json.dumps(preview.to_dict(), indent=2, default=_json_default) + "\n")
    partial.replace(paths["report"])
    return paths



def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")
