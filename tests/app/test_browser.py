"""The saved Meshcat replay renders the scene, and the camera's video plays, in a real
browser (headless Chromium).

The replay of a run and, as the control, Drake's viewer with an empty scene looked at from
the same framed camera pose are both screenshotted: what differs is what the replay drew.
The control must show the viewer (a WebGL background, not a blank page); the replay must
show the target where the framing puts it (its plates projected through Meshcat's camera
are dark where the screenshot has them) and large (a useful part of the view), the arm's
blue, the camera's magenta frustum, objects filling the central region, and the legend.
Flags: the usual headless set, never --virtual-time-budget for a replay (Meshcat's page
never goes idle); the video's page, which does, uses it to let the video load before its
DOM is dumped.
"""

import json
import os
import re
import shutil
import subprocess
import tempfile
import time

import cv2
import numpy as np
import pytest

from ivs_drake.drake.run import run_drake
from ivs_drake.drake.visualization import (
    MESHCAT_FOV_DEG,
    PATHS,
    frame_scene,
    save_recording,
    scene_points,
    start_meshcat,
)
from ivs_drake.report.video import CameraVideo
from ivs_drake.scenario import load_scenario

WINDOW_PX = (1280, 900)
TIMEOUT_S = 60.0
CHANGED_LEVEL = 20  # a pixel channel differing by more than this (0-255) has changed
MIN_BLUE_PX = 300  # the arm's links (rgba 0.30 0.55 0.80), measured: about 1600
BLUE_OVER_RED, MIN_BLUE = 60, 150  # a pixel of the arm's blue: B - R and B (0-255)
MIN_BACKGROUND_STD = 5.0  # the viewer's gradient and grid, measured: about 35
# Measured on the Fig. 7 replay: the target's plates cover 3.8 % of the view (the view
# Drake opened with before the framing: about 0.4 %), 97.5 % of their projection is dark;
# 12 % of the central region differs from the control (before: 1.8 %); 1260 magenta
# frustum pixels.
MIN_TARGET_FRACTION = 0.02
MIN_DARK_IN_TARGET = 0.8
DARK_LEVEL = 40  # the plates are black: every channel below this
MIN_CENTRE_CHANGED = 0.06
MIN_FRUSTUM_PX = 300


def _chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        reason = "headless Chromium not found (Debian package `chromium`)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{reason}: CI must install it (.ci/run)")
        pytest.skip(reason)
    return path


def _headless(chromium, profile) -> list[str]:
    """Chromium's command line, headless, without a GPU, network or a user's profile."""
    return [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
            f"--user-data-dir={profile}", f"--window-size={WINDOW_PX[0]},{WINDOW_PX[1]}"]


def _start_screenshot(chromium, html, png, profile):
    command = [*_headless(chromium, profile), f"--screenshot={png}", html.resolve().as_uri()]
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _screenshots(chromium, pages: dict, tmp_path) -> dict:
    """Screenshots (H, W, 3) RGB uint8 of {name: html path}, taken in parallel."""
    jobs = {}
    for name, html in pages.items():
        profile = tempfile.mkdtemp(prefix=f"chromium-{name}-", dir=tmp_path)
        png = tmp_path / f"{name}.png"
        jobs[name] = (png, _start_screenshot(chromium, html, png, profile))
    images = {}
    for name, (png, process) in jobs.items():
        try:
            _, stderr = process.communicate(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            pytest.fail(f"Chromium took more than {TIMEOUT_S} s on {name}")
        assert process.returncode == 0, f"Chromium failed on {name}: {stderr.decode()[-2000:]}"
        image = cv2.imread(str(png))
        assert image is not None, f"no screenshot of {name}"
        images[name] = image[..., ::-1]
    return images


def _project(points_W, eye, target, size_px, fov_deg=MESHCAT_FOV_DEG):
    """Pixels (N, 2) of world points in a screenshot of size_px (W, H) by Meshcat's
    perspective camera at eye looking at target, +z up (Meshcat.SetCameraPose)."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    W, H = size_px
    focal = (H / 2) / np.tan(np.radians(fov_deg) / 2)
    d = np.asarray(points_W, dtype=float) - eye
    z = d @ forward
    return np.column_stack([W / 2 + focal * (d @ right) / z, H / 2 - focal * (d @ up) / z])


def test_replay_frames_the_target_in_chromium(tmp_path):
    chromium = _chromium()
    scenario = load_scenario("paper")
    meshcat = start_meshcat()
    run = run_drake(scenario, mode="ideal", meshcat=meshcat)
    assert run.status == "converged", run.message
    for key in ("planned", "followed", "camera", "initial", "desired"):
        assert meshcat.HasPath(PATHS[key]), key
    # The control: an empty viewer framed as the replay was (the same camera pose).
    X_WT = scenario.robot.X_WT.X()
    p_WC = run.log["p_TC"] @ X_WT[:3, :3].T + X_WT[:3, 3]
    control = start_meshcat()
    eye, target = frame_scene(control, scene_points(scenario, X_WT, p_WC))
    replay_html = save_recording(meshcat, tmp_path / "replay.html")
    assert 'id="ivs-legend"' in replay_html.read_text()[-20000:]
    pages = {"replay": replay_html,
             "empty": save_recording(control, tmp_path / "empty.html", legend=False)}
    start = time.perf_counter()
    shots = _screenshots(chromium, pages, tmp_path)
    print(f"two screenshots in {time.perf_counter() - start:.1f} s")
    replay, empty = (shots[name].astype(int) for name in ("replay", "empty"))
    assert replay.shape == empty.shape == (WINDOW_PX[1], WINDOW_PX[0], 3)

    # The control: Drake's viewer ran (WebGL drew its background), not a blank page.
    assert empty.std() > MIN_BACKGROUND_STD, "the empty viewer is a uniform page"

    # The target: its plates projected through the framed camera cover a useful part of
    # the view, and the screenshot is dark there (drawn where the framing says).
    mask = np.zeros(replay.shape[:2], np.uint8)
    for vertices, _ in scenario.plates():
        uv = _project(vertices @ X_WT[:3, :3].T + X_WT[:3, 3], eye, target, WINDOW_PX)
        cv2.fillPoly(mask, [np.round(uv).astype(np.int32)], 1)
    on_target = mask.astype(bool)
    dark = replay.max(axis=2) < DARK_LEVEL
    print(f"target {on_target.mean():.4f} of the view, {dark[on_target].mean():.3f} dark")
    assert on_target.mean() > MIN_TARGET_FRACTION
    assert dark[on_target].mean() > MIN_DARK_IN_TARGET

    changed = np.abs(replay - empty).max(axis=2) > CHANGED_LEVEL
    H, W = changed.shape
    centre = changed[H // 4:3 * H // 4, W // 4:3 * W // 4].mean()
    print(f"{centre:.4f} of the central region differs from the control")
    assert centre > MIN_CENTRE_CHANGED
    r, g, b = replay[..., 0], replay[..., 1], replay[..., 2]
    blue = changed & (b - r > BLUE_OVER_RED) & (b > MIN_BLUE)
    assert blue.sum() > MIN_BLUE_PX, f"only {blue.sum()} blue pixels of the arm"
    magenta = changed & (r > 150) & (b > 150) & (g < 100)
    assert magenta.sum() > MIN_FRUSTUM_PX, f"only {magenta.sum()} pixels of the frustum"
    legend = changed[H - 120:H - 10, 10:290]  # the legend box, bottom left
    assert legend.mean() > 0.5


#: A page that plays a video (its file name in the <video>) and writes what the browser
#: made of it into <pre id="report">: its duration (s) and frame size (px), or the error.
VIDEO_PAGE = """<!doctype html><html><body>
<video id="video" src="{name}" muted preload="auto"></video><pre id="report">pending</pre>
<script>
const video = document.getElementById("video"), report = document.getElementById("report");
video.addEventListener("loadedmetadata", () => {{ report.textContent = JSON.stringify(
  {{duration_s: video.duration, width_px: video.videoWidth, height_px: video.videoHeight}}); }});
video.addEventListener("error", () => {{ report.textContent = JSON.stringify(
  {{error: video.error ? video.error.code + " " + video.error.message : "unknown"}}); }});
</script></body></html>"""


def _played(chromium, video, tmp_path) -> dict:
    """What headless Chromium reports of ``video`` in a <video> on a file:// page."""
    page = video.with_name("video.html")
    page.write_text(VIDEO_PAGE.format(name=video.name))
    profile = tempfile.mkdtemp(prefix="chromium-video-", dir=tmp_path)
    done = subprocess.run([*_headless(chromium, profile), "--virtual-time-budget=10000",
                           "--dump-dom", page.resolve().as_uri()],
                          capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, f"Chromium failed: {done.stderr[-2000:]}"
    found = re.search(r'<pre id="report">(.*?)</pre>', done.stdout, re.DOTALL)
    assert found, done.stdout[-2000:]
    return json.loads(found.group(1).replace("&quot;", '"'))


@pytest.mark.slow
def test_camera_video_plays_in_chromium(tmp_path):
    """The rendered run of the paper's Fig. 5 (about 3 s before it leaves the image), its
    video streamed as ``run --video`` does: Chromium plays it, as long as the run and as
    large as the camera's image."""
    chromium = _chromium()
    scenario = load_scenario("paper")
    fps = 1.0 / scenario.camera.period_s
    video = CameraVideo(tmp_path / "camera", fps, ids=scenario.mark_ids())
    run = run_drake(scenario, mode="rendered", potentials="none", on_frame=video.add)
    path = video.close()
    assert run.status == "fov_exit", run.message
    frames = len(run.log["t_s"])
    assert frames > 10 and path.suffix in (".webm", ".mp4"), path
    played = _played(chromium, path, tmp_path)
    print(f"{path.name} ({video.codec}): {played}, {frames} frames at {fps:g} fps")
    assert "error" not in played, f"Chromium cannot play {path.name}: {played['error']}"
    assert (played["width_px"], played["height_px"]) == (scenario.camera.width_px,
                                                         scenario.camera.height_px)
    assert abs(played["duration_s"] - frames / fps) <= 1.0 / fps
