"""The video clock: frame k is taken at t_k = k T (T the video period, from t = 0).

The one definition of which frame a time belongs to and of whether a time is a video
instant, shared by every loop (the no-Drake loop computes t = k T; Drake's periodic events
fire at k T too, and a dynamic arm's integrator steps fall in between).
"""

from __future__ import annotations

#: Two times closer than this, relative to max(1 s, |t|), are the same video instant: far
#: above the rounding of k T (1e-16 relative), far below a plant step between frames (a
#: dynamic arm's, >= 1e-4 s) and below the 1e-9 s past a frame a simulation may be
#: advanced to in order to run that frame's events (a time between frames).
FRAME_TIME_RTOL = 1e-12


def frame_index(t_s: float, period_s: float) -> int:
    """The index k of the video frame nearest to the time t_s (s): round(t_s / period_s)."""
    return round(t_s / period_s)


def is_frame_time(t_s: float, period_s: float) -> bool:
    """Whether t_s (s) is a video instant k period_s (within :data:`FRAME_TIME_RTOL`)."""
    k = round(t_s / period_s)
    return abs(t_s - k * period_s) <= FRAME_TIME_RTOL * max(1.0, abs(t_s))
