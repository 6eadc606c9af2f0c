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
                "unreachable", "joint_limit", "diverged", "timeout")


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

    def check(self, t_s, s, found, true_margin_px, hidden, distance_m):
        """(status, message) after the frame at t_s, or (None, "") to go on.

        Args:
            s: (n, 2) extracted features (NaN where not found); found: (n,) bool.
            true_margin_px: (n,) ground-truth border margin of each mark's projection.
            hidden: (n,) ground-truth occlusion. distance_m: camera to target origin.
        """
        lost = ~np.asarray(found, dtype=bool)
        if lost.any() or np.any(true_margin_px < 0) or np.any(hidden):
            out = np.asarray(true_margin_px) < 0
            if out.any():
                return "fov_exit", f"t = {t_s:.2f} s: marks {_ids(out)} left the image"
            if np.any(hidden):
                return "occluded", f"t = {t_s:.2f} s: marks {_ids(hidden)} hidden"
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
