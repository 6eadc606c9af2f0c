"""The command line's progress lines on stderr: a run's simulated time against the end it
expects, a campaign's bar with the time left (rewritten in place on a terminal, a line every
few seconds in a log), and the time spent on a step that has no progress of its own (the
plan and its checks before a run's first frame, a preview): :meth:`StatusLine.ticking`."""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import time

#: Seconds between two progress lines when stderr is not a terminal (a log file, a pipe,
#: CI): one line each time instead of one line rewritten by carriage returns.
PROGRESS_LOG_EVERY_S = 5.0
#: Seconds between two updates of the progress line on a terminal.
PROGRESS_TTY_EVERY_S = 0.25


class StatusLine:
    """One status line on stderr: on a terminal rewritten in place ("\\r") at most every
    PROGRESS_TTY_EVERY_S; otherwise printed as a new line at most every
    PROGRESS_LOG_EVERY_S (the environment variable IVS_DRAKE_PROGRESS_EVERY_S overrides
    it), so that a log gets a line every few seconds, not one very long line."""

    def __init__(self, stream=None):
        self.stream = sys.stderr if stream is None else stream
        try:
            self.tty = self.stream.isatty()
        except (AttributeError, ValueError):
            self.tty = False
        every = os.environ.get("IVS_DRAKE_PROGRESS_EVERY_S", "")
        try:
            every = float(every) if every else None
        except ValueError:
            every = None
        self.every_s = PROGRESS_TTY_EVERY_S if self.tty else (
            PROGRESS_LOG_EVERY_S if every is None or not every >= 0 else every)
        self.last, self.mid_line, self.width = -math.inf, False, 0
        self._lock, self._shown = threading.Lock(), False

    def show(self, text: str, *, force: bool = False) -> None:
        with self._lock:
            self._shown = True  # the caller's own progress: a ticking line stops
            self._show(text, force)

    def _show(self, text: str, force: bool) -> None:
        now = time.perf_counter()
        if not force and now - self.last < self.every_s:
            return
        self.last = now
        if self.tty:
            pad = " " * max(self.width - len(text), 0)
            print(f"\r{text}{pad}", end="", file=self.stream, flush=True)
            self.width, self.mid_line = len(text), True
        else:
            print(text, file=self.stream, flush=True)

    @contextlib.contextmanager
    def ticking(self, label: str):
        """While the block runs, "  LABEL: 0:25 elapsed" every interval from a thread (on a
        terminal every second), the first after an interval (a short step shows nothing),
        until the block ends (the line is then ended) or :meth:`show` shows the caller's own
        progress."""
        stop, start = threading.Event(), time.perf_counter()
        every_s = min(self.every_s, 1.0) if self.tty else self.every_s

        def tick():
            while not stop.wait(max(every_s, 0.05)):
                with self._lock:
                    if self._shown:
                        return
                    self._show(f"  {label}: {duration(time.perf_counter() - start)} elapsed",
                               True)

        thread = threading.Thread(target=tick, name="ivs-drake-progress", daemon=True)
        thread.start()
        try:
            yield self
        finally:
            stop.set()
            thread.join()
            self.end()

    def end(self) -> None:
        """End the line (before a message) when it is not ended."""
        if self.mid_line:
            print(file=self.stream, flush=True)
            self.mid_line, self.width = False, 0


def duration(seconds: float) -> str:
    """A wall-clock duration as m:ss (h:mm:ss from an hour on)."""
    seconds = max(round(seconds), 0)
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else \
        f"{rest // 60}:{rest % 60:02d}"


class RunProgress(StatusLine):
    """The run's simulated time against the end it expects: "t =   2.7 s of about 15.9 s
    (0:11 left; at most 74.9 s)". The expected end is the end of the planned path plus
    the convergence hold (see run_drake's ``progress``); the time left, in wall-clock
    time, follows from the run's speed so far; the timeout bound is kept in brackets."""

    def __init__(self, stream=None):
        super().__init__(stream)
        self.start = None

    def __call__(self, t_s: float, expected_end_s: float | None, horizon_s: float) -> None:
        now = time.perf_counter()
        if self.start is None:
            self.start = (now, t_s)
        text = f"  t = {t_s:5.1f} s"
        if expected_end_s is None:
            text += f" (at most {horizon_s:.1f} s)"
        elif t_s <= expected_end_s:
            wall, sim = now - self.start[0], t_s - self.start[1]
            left = f"{duration((expected_end_s - t_s) * wall / sim)} left; " if sim > 0 \
                and wall > 0 else ""
            text += f" of about {expected_end_s:.1f} s ({left}at most {horizon_s:.1f} s)"
        else:
            text += (f" (later than the expected {expected_end_s:.1f} s: not converged yet; "
                     f"at most {horizon_s:.1f} s)")
        self.show(text)



class CampaignBar(StatusLine):
    """A plain-text progress bar on stderr with the time left and the ETA:
    "[#####.....] 12/40 runs, 1:02 elapsed, about 2:25 left (ETA 14:32)". The time left
    extrapolates the rate of the runs finished in this process (rows skipped by --resume
    do not count); the first and the last state are always shown."""

    def __init__(self, width: int = 30, stream=None):
        super().__init__(stream)
        self.bar_width, self.start = width, None

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if self.start is None:
            self.start = (now, done)
        filled = self.bar_width * done // max(total, 1)
        text = f"[{'#' * filled}{'.' * (self.bar_width - filled)}] {done}/{total} runs"
        elapsed, finished = now - self.start[0], done - self.start[1]
        if finished > 0:
            text += f", {duration(elapsed)} elapsed"
            if done < total:
                left = elapsed / finished * (total - done)
                eta = time.strftime("%H:%M", time.localtime(time.time() + left))
                text += f", about {duration(left)} left (ETA {eta})"
        first, last = finished == 0, done >= total
        self.show(text, force=first or last)
        if last:
            self.end()
