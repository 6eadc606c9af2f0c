"""Run supervision: when does a servoing run end, and with which status.

Shared by the ideal closed loop and the Drake diagram, so that both report outcomes
with the same definitions. The controller itself only sees the extracted features and
stops (zero velocity) as soon as one is missing; the supervisor then says why, using
ground truth that the method never sees (true projection, ray casting or label image).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Outcomes of a run: "converged" is success, every other one a failure.
RUN_STATUSES = ("converged", "fov_exit", "occluded", "feature_lost", "local_minimum",
                "unreachable", "joint_limit", "diverged", "timeout", "reconstruction_failed")


@dataclass
class Supervisor:
    """Decides the status of a run frame by frame.

    Args:
        s_star: (n, 2) the final desired features (pixels).
        path_duration_s: end time of the planned trajectory (0 for classic IBVS).
        converged_error_px: RMS error below which the task is done...
        converged_hold_s: ...held for this long after the end of the path.
        timeout_s: time allowed after the end of the path.
        divergence_distance_m: the camera farther than this from the target has run away.
        period_s: the video period.
    """

    s_star: np.ndarray
    path_duration_s: float
    converged_error_px: float
    converged_hold_s: float
    timeout_s: float
    divergence_distance_m: float
    period_s: float
    _held_s: float = 0.0

    def check(self, t_s, s, found, outside, hidden, distance_m, *, touching=None,
              partly_hidden=None):
        """(status, message) after the frame at t_s, or (None, "") to go on.

        The run stops when a mark is not found, or the ground truth says it is outside
        the image or hidden. The status says why: "fov_exit" when a mark outside, or a
        lost mark touching the border, explains it; else "occluded" when a mark hidden,
        or a lost mark partly hidden, does; else "feature_lost".

        Args:
            s: (n, 2) extracted features (NaN where not found); found: (n,) bool.
            outside: (n,) ground truth: the mark's centre is outside the image.
            hidden: (n,) ground truth: the mark is hidden.
            distance_m: camera to target origin.
            touching, partly_hidden: (n,) the mark's disk touches the border / is partly
                hidden (default: outside / hidden), to explain a lost mark.
        """
        lost = ~np.asarray(found, dtype=bool)
        outside, hidden = np.asarray(outside, dtype=bool), np.asarray(hidden, dtype=bool)
        touching = outside if touching is None else np.asarray(touching, dtype=bool) | outside
        partly = hidden if partly_hidden is None else np.asarray(partly_hidden, dtype=bool) | hidden
        if lost.any() or outside.any() or hidden.any():
            at_border = outside | (touching & lost)
            if at_border.any():
                return "fov_exit", f"t = {t_s:.2f} s: marks {_ids(at_border)} left the image"
            occluded = hidden | (partly & lost)
            if occluded.any():
                return "occluded", f"t = {t_s:.2f} s: marks {_ids(occluded)} hidden"
            return "feature_lost", f"t = {t_s:.2f} s: marks {_ids(lost)} not found"
        if distance_m > self.divergence_distance_m:
            return "diverged", f"t = {t_s:.2f} s: the camera ran away ({distance_m:.2f} m)"
        error = rms_error_px(s, self.s_star)
        if t_s >= self.path_duration_s and error < self.converged_error_px:
            self._held_s += self.period_s
            if self._held_s > self.converged_hold_s:
                return "converged", f"t = {t_s:.2f} s: error {error:.3f} px RMS"
        else:
            self._held_s = 0.0
        if t_s > self.path_duration_s + self.timeout_s:
            return "timeout", (f"t = {t_s:.2f} s: error {error:.2f} px RMS, not converged "
                               f"{self.timeout_s} s after the end of the path")
        return None, ""


def rms_error_px(s, s_star) -> float:
    """RMS over the marks of |s_j - s*_j| (pixels)."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(s) - s_star) ** 2, axis=-1))))


def _ids(mask) -> list[int]:
    """1-based mark numbers (the paper's) of a boolean mask over 0-based indices."""
    return [int(i) + 1 for i in np.flatnonzero(mask)]
