"""Drake's Meshcat, bound to localhost, and the recording of a run as one HTML file.

A replay worth opening: the view framed on the target and the camera's poses
(:func:`frame_scene`), the camera's frustum (the pyramid of what it sees) drawn still at
the initial and the desired poses (:func:`draw_camera_poses`) and riding with the camera
through the recording (:func:`animate_camera`), the planned and the followed camera paths
in distinct colours, and a legend (:data:`LEGEND`) written into the saved HTML page
(:func:`save_recording`).
"""

from __future__ import annotations

import html
import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform

from ..core.pose import transform_points

#: Colours of the replay's own objects (the robot and the target keep their own).
PLANNED_RGBA = Rgba(0.1, 0.4, 1.0, 1.0)
FOLLOWED_RGBA = Rgba(1.0, 0.5, 0.0, 1.0)
CAMERA_RGBA = Rgba(0.85, 0.0, 0.85, 1.0)
INITIAL_RGBA = Rgba(0.55, 0.55, 0.55, 1.0)
DESIRED_RGBA = Rgba(0.0, 0.75, 0.2, 1.0)
#: Meshcat paths of those objects (absolute: under Drake's default prefix /drake).
PATHS = {"planned": "/drake/paths/planned", "followed": "/drake/paths/executed",
         "camera": "/drake/frustums/camera", "initial": "/drake/frustums/initial",
         "desired": "/drake/frustums/desired"}
#: (key of PATHS, colour, legend text) in the order of the page's legend.
LEGEND = (("planned", PLANNED_RGBA, "planned camera path"),
          ("followed", FOLLOWED_RGBA, "followed camera path"),
          ("camera", CAMERA_RGBA, "camera frustum (moves with the replay)"),
          ("initial", INITIAL_RGBA, "camera at the start"),
          ("desired", DESIRED_RGBA, "desired camera pose"))
#: Vertical field of view of Meshcat's default camera (degrees), for the framing.
MESHCAT_FOV_DEG = 75.0


def start_meshcat(port: int | None = None, *, quiet: bool = False) -> Meshcat:
    """A Meshcat server on localhost only (Drake's default host binds every interface).

    Drake's Meshcat always serves: it starts listening when constructed, and a recording
    (:func:`save_recording`) is made through it, so a run that writes its replay has a
    server whether or not anyone opens it.

    Args:
        port: TCP port; None lets Drake pick a free one (7000 and up).
        quiet: silence Drake's "Meshcat listening for connections at ..." log line (the
            ``drake`` logger held at WARNING while the server starts), for a server that
            only records: the caller prints ``web_url()`` when the viewer was asked for.
    """
    params = MeshcatParams()
    params.host = "localhost"
    if port is not None:
        params.port = port
    if not quiet:
        return Meshcat(params)
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(level, logging.WARNING))
    try:
        return Meshcat(params)
    finally:
        logger.setLevel(level)


def frustum_segments(K, width_px: int, height_px: int, depth_m: float):
    """(start (3, 8), end (3, 8)): the camera's frustum in its frame C (+x right, +y down,
    +z the optical axis): the 4 rays from the centre to the image corners at depth depth_m
    and the 4 edges of that rectangle."""
    K = np.asarray(K, dtype=float)
    corners = np.array([[0.0, 0.0, 1.0], [width_px, 0.0, 1.0], [width_px, height_px, 1.0],
                        [0.0, height_px, 1.0]])
    p_C = depth_m * (np.linalg.solve(K, corners.T))  # (3, 4) at Z = depth_m
    start = np.hstack([np.zeros((3, 4)), p_C])
    end = np.hstack([p_C, np.roll(p_C, -1, axis=1)])
    return np.asfortranarray(start), np.asfortranarray(end)


def draw_frustum(meshcat: Meshcat, path: str, K, width_px: int, height_px: int, *,
                 X_WC=None, depth_m: float = 0.1, rgba: Rgba = CAMERA_RGBA,
                 line_width: float = 2.0) -> None:
    """The camera's frustum (:func:`frustum_segments`) at ``path``, placed at X_WC (4, 4)
    if given (else where the path's transform puts it)."""
    start, end = frustum_segments(K, width_px, height_px, depth_m)
    meshcat.SetLineSegments(path, start, end, line_width, rgba)
    if X_WC is not None:
        meshcat.SetTransform(path, RigidTransform(np.asarray(X_WC, dtype=float)))


def frame_scene(meshcat: Meshcat, points_W, *, direction=(1.0, -0.6, 0.9),
                fov_deg: float = MESHCAT_FOV_DEG, aspect: float = 4.0 / 3.0,
                fill: float = 0.9):
    """Point Meshcat's camera at the centre of points_W (N, 3) from ``direction`` (world,
    towards the eye), as near as lets every point project inside ``fill`` of the view
    (vertical field of view fov_deg, at least ``aspect`` times as wide: a window wider
    than 4:3 shows more on the sides). Returns (eye (3,), target (3,)); the view's up is
    the world's +z (Meshcat.SetCameraPose)."""
    points = np.asarray(points_W, dtype=float).reshape(-1, 3)
    points = points[np.all(np.isfinite(points), axis=1)]
    if not len(points):
        raise ValueError("frame_scene needs at least one finite point")
    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    back = np.asarray(direction, dtype=float)
    back = back / np.linalg.norm(back)  # from the target towards the eye
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right)
    up = np.cross(right, -back)
    q = points - target
    tan_v = fill * np.tan(np.radians(fov_deg) / 2)
    # a point at q is seen at depth d - q.back: inside the view when |q.right| <= depth
    # aspect tan_v and |q.up| <= depth tan_v
    distance = float(np.max(np.concatenate([
        q @ back + np.abs(q @ right) / (aspect * tan_v), q @ back + np.abs(q @ up) / tan_v,
        q @ back + 0.05])))
    eye = target + max(distance, 0.1) * back
    meshcat.SetCameraPose(eye, target)
    return eye, target


def draw_camera_poses(meshcat: Meshcat, *, K, width_px: int, height_px: int, X_WC_initial,
                      X_WC_desired, points_W, depth_m: float = 0.1) -> None:
    """Before the run: the still frustums at the initial and the desired camera poses
    (4, 4 each) and the view framed on points_W (N, 3), e.g. the marks and both poses.
    K, width_px, height_px: the camera's intrinsics and image size."""
    for key, X_WC, rgba in (("initial", X_WC_initial, INITIAL_RGBA),
                            ("desired", X_WC_desired, DESIRED_RGBA)):
        draw_frustum(meshcat, PATHS[key], K, width_px, height_px, X_WC=X_WC,
                     depth_m=depth_m, rgba=rgba)
    frame_scene(meshcat, points_W)


def animate_camera(meshcat: Meshcat, *, K, width_px: int, height_px: int, X_WC_frames,
                   times_s, points_W, depth_m: float = 0.1) -> None:
    """After the run: the frustum riding with the camera through the recording (call
    after the visualizer's StopRecording and before PublishRecording) and the view framed
    again on points_W (N, 3), e.g. the marks and the followed path.

    Args:
        X_WC_frames: (F, 4, 4) the camera's poses at the logged frames, times_s (F,).
    """
    X_WC_frames = np.asarray(X_WC_frames, dtype=float).reshape(-1, 4, 4)
    if len(X_WC_frames):
        draw_frustum(meshcat, PATHS["camera"], K, width_px, height_px, X_WC=X_WC_frames[-1],
                     depth_m=depth_m, rgba=CAMERA_RGBA, line_width=3.0)
        recording = meshcat.get_mutable_recording()
        for t, X_WC in zip(np.asarray(times_s, dtype=float), X_WC_frames):
            if t >= recording.start_time():
                recording.SetTransform(recording.frame(t), PATHS["camera"], RigidTransform(X_WC))
    frame_scene(meshcat, points_W)


def frustum_camera(scenario) -> dict:
    """{K, width_px, height_px} of the scenario's true camera, for the frustums."""
    cam = scenario.camera
    return {"K": scenario.true_intrinsics().K, "width_px": cam.width_px,
            "height_px": cam.height_px}


def scene_points(scenario, X_WT, p_WC) -> np.ndarray:
    """What the replay's view frames (N, 3) in W: the marks (the target at X_WT (4, 4)),
    the desired camera position and the camera positions p_WC (K, 3)."""
    X_WT = np.asarray(X_WT, dtype=float)
    p_WM = transform_points(X_WT, scenario.p_TM())
    p_WC = np.asarray(p_WC, dtype=float).reshape(-1, 3)
    return np.vstack([p_WM, (X_WT @ scenario.X_TD())[:3, 3], p_WC])


def legend_html(entries=LEGEND) -> str:
    """The replay page's legend: a small fixed box, one coloured line per entry."""
    rows = "".join(
        f'<div><span style="display:inline-block;width:22px;height:4px;margin:0 6px 3px 0;'
        f'background:rgb({int(255 * c.r())},{int(255 * c.g())},{int(255 * c.b())})"></span>'
        f"{html.escape(text)}</div>" for _, c, text in entries)
    return ('<div id="ivs-legend" style="position:fixed;left:10px;bottom:10px;z-index:10;'
            'background:rgba(255,255,255,0.85);padding:6px 10px;border-radius:4px;'
            'font:13px sans-serif;color:#222;pointer-events:none">'
            f"<b>ivs_drake replay</b>{rows}</div>")


def save_recording(meshcat: Meshcat, path, legend: bool = True) -> Path:
    """Write the Meshcat scene (with its published recording) as one self-contained HTML
    file: Drake's JavaScript is embedded, no server or internet is needed to replay it.
    legend: add :func:`legend_html` to the page (the replay's colours)."""
    path = Path(path)
    page = meshcat.StaticHtml()
    if legend and "</body>" in page:
        head, tail = page.rsplit("</body>", 1)
        page = f"{head}{legend_html()}\n</body>{tail}"
    path.write_text(page)
    return path
