"""A video of what the camera saw: the rendered frames of a run with the tracked features
s, the planned reference s*(t) and the desired image s* overlaid (``ivs-drake run --video``).

:class:`CameraVideo` is fed one frame at a time (``add``, e.g. as run_drake's ``on_frame``)
and streams it through OpenCV's VideoWriter in the first format of :data:`CODECS` that
opens, each one a web browser plays: ``camera.mp4`` (H.264) or ``camera.webm`` (VP8,
VP9), ``camera.mp4`` (AV1). When none opens (an OpenCV built without those encoders), the
frames are kept, halved in size, and written as an animated GIF (``camera.gif``, Pillow) at
``close``, and :meth:`CameraVideo.describe` says so. Nothing is created or kept unless a
video is asked for. No pydrake here.

Overlay (BGR drawing on the RGB frame): desired s*: green circles; planned s*(t): cyan
dots, with a thin cyan line from each tracked feature to its reference; tracked s: red
crosses with the mark's id, and its trail since the start in the mark's colour; the time
at the top left and a legend at the bottom.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

import cv2
import numpy as np

#: (FourCC, file suffix) tried in order, every one a format browsers play. H.264 in MP4
#: first, where OpenCV's FFmpeg has an H.264 encoder (opencv-python's wheels have none:
#: their LGPL FFmpeg lacks libx264 and tries only a V4L2 hardware encoder); then VP8 in
#: WebM (libvpx, in the wheels: 6 ms a smooth 640x480 frame on these machines, 20 ms a
#: noisy one), VP9 (eight times slower than VP8 there) and AV1 (no encoder in the wheels). MPEG-4 Part 2
#: (``mp4v``) always opens but no browser decodes it, so it is not tried.
CODECS = (("avc1", ".mp4"), ("VP80", ".webm"), ("VP90", ".webm"), ("av01", ".mp4"))
#: Every suffix a video of :class:`CameraVideo` may have (the GIF fallback's last).
SUFFIXES = (".mp4", ".webm", ".gif")
#: Colours (R, G, B) of the overlay.
DESIRED_RGB, PLANNED_RGB, TRACKED_RGB = (60, 230, 60), (40, 220, 255), (255, 50, 50)
_TAB10 = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
          (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


class CameraVideo:
    """Streams annotated frames to ``path`` with the suffix of the format that opens
    (:data:`CODECS`; ``.gif`` if none does). An earlier video at ``path`` (any suffix of
    :data:`SUFFIXES`) is removed first.

    Args:
        path: the file to write, e.g. ``out/camera`` (its suffix, if any, is replaced).
            fps: frames per second (1 / the video period).
        s_goal: (n, 2) the desired image s* (pixels; None: given with the frames); ids:
            the marks' ids (n).
        codecs: (FourCC, suffix) pairs to try (default :data:`CODECS`; () forces the GIF
            fallback).
    """

    def __init__(self, path, fps: float, s_goal=None, ids=(), codecs=CODECS):
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0, got {fps}")
        self.path = Path(path).with_suffix("")
        for suffix in SUFFIXES:
            self.path.with_suffix(suffix).unlink(missing_ok=True)
        self.fps = float(fps)
        self.s_goal = None if s_goal is None else np.asarray(s_goal, dtype=float).reshape(-1, 2)
        self.ids = [str(i) for i in ids]
        self.codecs = tuple(codecs)
        self.codec: str | None = None  # the FourCC that opened, None for the GIF fallback
        self.frames = 0
        self._writer = None
        self._file: Path | None = None  # the writer's file
        self._gif: list | None = None
        self._trail: list[np.ndarray] = []
        self.written: Path | None = None

    def add(self, t_s: float, rgba, s, s_ref, s_goal=None) -> None:
        """Append one frame: the rendered image rgba (H, W, 3 or 4) uint8 at time t_s, the
        tracked features s (n, 2; NaN where a mark is not found), the reference s*(t)
        (n, 2) and, if given, the desired image s* (n, 2: replaces the constructor's)."""
        if s_goal is not None:
            self.s_goal = np.asarray(s_goal, dtype=float).reshape(-1, 2)
        image = np.ascontiguousarray(np.asarray(rgba)[..., :3], dtype=np.uint8)
        height, width = image.shape[:2]
        if self._writer is None and self._gif is None:
            self._open(width, height)
        frame = self.annotate(image, t_s, s, s_ref)
        if self._writer is not None:
            self._writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        else:
            self._gif.append(cv2.resize(frame, (width // 2, height // 2),
                                        interpolation=cv2.INTER_AREA))
        self.frames += 1

    def annotate(self, image, t_s: float, s, s_ref) -> np.ndarray:
        """The frame (H, W, 3) RGB with the overlay (a copy of image)."""
        frame = image.copy()
        s = np.asarray(s, dtype=float).reshape(-1, 2)
        s_ref = np.asarray(s_ref, dtype=float).reshape(-1, 2)
        self._trail.append(s.copy())
        trail = np.array(self._trail)
        for j in range(len(s)):
            colour = _TAB10[j % len(_TAB10)]
            points = trail[:, j]
            points = points[np.all(np.isfinite(points), axis=1)]
            if len(points) >= 2:
                cv2.polylines(frame, [np.round(points).astype(np.int32).reshape(-1, 1, 2)],
                              False, colour, 1, cv2.LINE_AA)
        for goal in (() if self.s_goal is None else self.s_goal):
            if np.all(np.isfinite(goal)):
                cv2.circle(frame, _px(goal), 9, DESIRED_RGB, 1, cv2.LINE_AA)
        for j in range(len(s)):
            if np.all(np.isfinite(s_ref[j])):
                if np.all(np.isfinite(s[j])):
                    cv2.line(frame, _px(s[j]), _px(s_ref[j]), PLANNED_RGB, 1, cv2.LINE_AA)
                cv2.circle(frame, _px(s_ref[j]), 3, PLANNED_RGB, -1, cv2.LINE_AA)
            if np.all(np.isfinite(s[j])):
                cv2.drawMarker(frame, _px(s[j]), TRACKED_RGB, cv2.MARKER_CROSS, 12, 1,
                               cv2.LINE_AA)
                name = self.ids[j] if j < len(self.ids) else str(j + 1)
                _text(frame, name, _px(s[j] + [7.0, -7.0]), (255, 255, 0), 0.4)
        _text(frame, f"t = {t_s:5.2f} s", (8, 20), (255, 255, 255), 0.55)
        h = frame.shape[0]
        x = 8
        for label, colour in (("+ tracked s", TRACKED_RGB), ("o planned s*(t)", PLANNED_RGB),
                              ("O desired s*", DESIRED_RGB)):
            _text(frame, label, (x, h - 10), colour, 0.45)
            x += 9 * len(label) + 16
        return frame

    def close(self) -> Path | None:
        """Finish the file; returns the path written (None without any frame)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
            self.written = self._file
        elif self._gif:
            from PIL import Image

            gif = self.path.with_suffix(".gif")
            images = [Image.fromarray(frame) for frame in self._gif]
            images[0].save(gif, save_all=True, append_images=images[1:], loop=0,
                           duration=max(round(1000.0 / self.fps), 20))
            self._gif = None
            self.written = gif
        return self.written

    def describe(self, folder: Path | None = None) -> str:
        """One line on what was written: the file, its frames and format, or why a GIF;
        ``folder``: where the file is now, when its folder was moved since (the file's
        name in it is shown)."""
        if self.written is None:
            return "no frame rendered"
        shown = self.written if folder is None else Path(folder) / self.written.name
        if self.codec is None:
            tried = ", ".join(code for code, _ in self.codecs) or "none"
            return (f"{shown} ({self.frames} frames, GIF: OpenCV opened no browser "
                    f"video encoder, tried {tried})")
        return f"{shown} ({self.frames} frames, {self.codec})"

    def _open(self, width: int, height: int) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for code, suffix in self.codecs:
            path = self.path.with_suffix(suffix)
            with _stderr_silenced():  # FFmpeg's lines on each encoder it tries
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*code), self.fps,
                                         (width, height))
            if writer.isOpened():
                self._writer, self.codec, self._file = writer, code, path
                return
            writer.release()
            path.unlink(missing_ok=True)  # a writer that did not open may leave a stub
        self._gif = []


@contextlib.contextmanager
def _stderr_silenced():
    """File descriptor 2 sent to os.devnull: what FFmpeg and OpenCV's C++ log print while
    a writer opens (e.g. "tag 'VP80' is not supported with ... 'webm'", harmless; an
    encoder that fails to open). Whether it opened is checked, and said, by the caller."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def count_frames(path) -> int:
    """Frames in a video file, decoded one by one with cv2.VideoCapture (a GIF: with
    Pillow)."""
    path = Path(path)
    if path.suffix == ".gif":
        from PIL import Image

        with Image.open(path) as image:
            return int(getattr(image, "n_frames", 1))
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise ValueError(f"{path}: cannot be opened as a video")
    frames = 0
    while capture.read()[0]:
        frames += 1
    capture.release()
    return frames


def _px(uv) -> tuple[int, int]:
    u, v = np.clip(np.asarray(uv, dtype=float), -1e5, 1e5)  # far outside: still drawable
    return round(u), round(v)


def _text(frame, text: str, origin, colour, scale: float) -> None:
    """Text with a black outline, legible on any background."""
    cv2.putText(frame, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3,
                cv2.LINE_AA)
    cv2.putText(frame, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)
