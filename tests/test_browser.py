"""The saved Meshcat replay renders the scene in a real browser (headless Chromium).

The replay of a run and, as the control, Drake's viewer with an empty scene are both
screenshotted. The control must show the viewer (a WebGL background, not a blank page);
the replay must differ from it by a compact object carrying the arm's blue: robot and
target drawn, not a blank or an empty viewer. Flags: /work/shared/DRAKE_NOTES.md (never
--virtual-time-budget: Meshcat's page never goes idle).
"""

import os
import shutil
import subprocess
import tempfile
import time

import cv2
import numpy as np
import pytest

from ivs_drake.drake.run import run_drake
from ivs_drake.drake.visualization import save_recording, start_meshcat
from ivs_drake.scenario import load_scenario

WINDOW_PX = (1280, 900)
TIMEOUT_S = 60.0
CHANGED_LEVEL = 20  # a pixel channel differing by more than this (0-255) has changed
MIN_CHANGED_FRACTION, MAX_CHANGED_FRACTION = 0.002, 0.3  # measured: 0.0044
MIN_OBJECT_SIZE_PX = 50  # the changed region spans at least this much in x and in y
MIN_BLUE_PX = 300  # the arm's links (rgba 0.30 0.55 0.80), measured: about 1600
BLUE_OVER_RED, MIN_BLUE = 60, 150  # a pixel of the arm's blue: B - R and B (0-255)
MIN_BACKGROUND_STD = 5.0  # the viewer's gradient and grid, measured: about 35


def _chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        reason = "headless Chromium not found (Debian package `chromium`)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{reason}: CI must install it (.ci/run)")
        pytest.skip(reason)
    return path


def _start_screenshot(chromium, html, png, profile):
    command = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
               "--enable-unsafe-swiftshader", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
               f"--user-data-dir={profile}", f"--window-size={WINDOW_PX[0]},{WINDOW_PX[1]}",
               f"--screenshot={png}", html.resolve().as_uri()]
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


def test_replay_shows_robot_and_target_in_chromium(tmp_path):
    chromium = _chromium()
    meshcat = start_meshcat()
    run = run_drake(load_scenario("paper"), mode="ideal", meshcat=meshcat)
    assert run.status == "converged", run.message
    pages = {"replay": save_recording(meshcat, tmp_path / "replay.html"),
             "empty": save_recording(start_meshcat(), tmp_path / "empty.html")}
    start = time.perf_counter()
    shots = _screenshots(chromium, pages, tmp_path)
    print(f"two screenshots in {time.perf_counter() - start:.1f} s")
    replay, empty = (shots[name].astype(int) for name in ("replay", "empty"))
    assert replay.shape == empty.shape == (WINDOW_PX[1], WINDOW_PX[0], 3)

    # The control: Drake's viewer ran (WebGL drew its background), not a blank page.
    assert empty.std() > MIN_BACKGROUND_STD, "the empty viewer is a uniform page"

    changed = np.abs(replay - empty).max(axis=2) > CHANGED_LEVEL
    fraction = changed.mean()
    assert MIN_CHANGED_FRACTION < fraction < MAX_CHANGED_FRACTION, (
        f"{fraction:.4f} of the pixels differ from the empty viewer")
    rows, cols = np.nonzero(changed)
    assert np.ptp(cols) >= MIN_OBJECT_SIZE_PX and np.ptp(rows) >= MIN_OBJECT_SIZE_PX
    r, b = replay[..., 0], replay[..., 2]
    blue = changed & (b - r > BLUE_OVER_RED) & (b > MIN_BLUE)
    assert blue.sum() > MIN_BLUE_PX, f"only {blue.sum()} blue pixels of the arm"
