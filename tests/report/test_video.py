"""The camera's video: the rendered frames of a run with the overlays, one video frame per
logged frame (read back with cv2.VideoCapture), in a format browsers play (camera.webm with
opencv-python's wheels; tests/app/test_browser.py plays it); the GIF fallback; --video only
for rendered runs."""

import json
import xml.etree.ElementTree as ET

import cv2
import numpy as np
import pytest

from ivs_drake.cli import main
from ivs_drake.report.video import CODECS, DESIRED_RGB, CameraVideo, count_frames


@pytest.mark.slow
def test_rendered_run_writes_one_video_frame_per_frame(tmp_path, capsys):
    """One rendered CLI run (the paper's Fig. 5: it leaves the image after about 3 s) with
    --video and vector figures."""
    out = tmp_path / "fig5"
    code = main(["run", "paper", "--potentials", "none", "--video", "--figure-format", "svg",
                 "--dpi", "50", "--out", str(out)])
    assert code == 3  # fov_exit
    metrics = json.loads((out / "metrics.json").read_text())
    frames = metrics["run"]["frames"]
    assert frames > 10
    video = out / "camera.webm"  # VP8: the wheels' FFmpeg has no H.264 encoder
    assert not (out / "camera.mp4").exists() and not (out / "camera.gif").exists()
    assert video.stat().st_size > 10_000
    assert count_frames(video) == frames
    capture = cv2.VideoCapture(str(video))
    assert capture.get(cv2.CAP_PROP_FPS) == pytest.approx(25.0)
    ok, first = capture.read()
    capture.release()
    assert ok and first.shape == (480, 640, 3)
    # the overlay is drawn: the desired s* circles in green (BGR in the file)
    b, g, r = (first[..., k].astype(int) for k in range(3))
    green = g - np.maximum(r, b) > 60  # the scene itself has no green (grey plates, marks)
    assert green.sum() > 100, green.sum()  # measured with mp4v: about 300
    assert f"video: {video} ({frames} frames, VP80)" in capsys.readouterr().err
    # --figure-format svg: every figure an SVG, none a PNG
    assert not list(out.glob("*.png"))
    svgs = sorted(p.name for p in out.glob("*.svg"))
    assert "combined_panels.svg" in svgs and "distance_mark7_P1.svg" in svgs
    assert ET.parse(out / "combined_panels.svg").getroot().tag.endswith("svg")


def test_video_needs_a_rendered_run_and_a_sane_dpi(tmp_path, capsys):
    assert main(["run", "paper", "--mode", "ideal", "--video", "--out", str(tmp_path)]) == 2
    assert "--video needs --mode rendered" in capsys.readouterr().err
    assert main(["run", "paper", "--dpi", "0", "--out", str(tmp_path)]) == 2
    assert "--dpi must be in" in capsys.readouterr().err
    assert not list(tmp_path.glob("camera.*"))


def test_gif_fallback_when_no_codec_opens(tmp_path):
    rng = np.random.default_rng(0)
    video = CameraVideo(tmp_path / "camera.mp4", 25.0, s_goal=[[100.0, 80.0], [300.0, 200.0]],
                        ids=[1, 2], codecs=())
    for k in range(7):
        image = rng.integers(0, 60, (240, 320, 4), dtype=np.uint8)
        s = np.array([[50.0 + 5 * k, 40.0], [np.nan, np.nan]])  # mark 2 not found
        video.add(0.04 * k, image, s, s + 3.0)
    assert video.close() == tmp_path / "camera.gif" and video.codec is None
    assert not (tmp_path / "camera.mp4").exists()
    assert count_frames(tmp_path / "camera.gif") == video.frames == 7
    assert "GIF: OpenCV opened no browser video encoder" in video.describe()
    frame = video.annotate(np.zeros((240, 320, 3), np.uint8), 0.0, s, s)
    ring = frame[70:91, 90:111].reshape(-1, 3).astype(int)  # the circle of s* at (100, 80)
    assert np.sum(np.all(np.abs(ring - DESIRED_RGB) < 40, axis=1)) > 20


def test_default_codec_writes_a_browser_format_and_replaces_an_older_video(tmp_path):
    (tmp_path / "camera.mp4").write_bytes(b"an earlier run's mp4v video")
    (tmp_path / "camera.gif").write_bytes(b"an earlier fallback")
    video = CameraVideo(tmp_path / "camera", 25.0, ids=[1])
    for k in range(12):
        video.add(0.04 * k, np.full((120, 160, 3), 90, np.uint8), [[40.0 + k, 50.0]],
                  [[40.0, 50.0]])
    written = video.close()
    assert (video.codec, written.suffix) in CODECS and video.codec != "mp4v"
    assert sorted(p.name for p in tmp_path.iterdir()) == [written.name]
    assert count_frames(written) == 12
