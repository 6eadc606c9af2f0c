"""Run supervision: when does a servoing run end, and with which status.

Shared by the ideal closed loop and the Drake diagram, so that both report outcomes
with the same definitions. The controller itself only sees the extracted features and
stops (zero velocity) as soon as one is missing; the supervisor then says why, using
ground truth that the method never sees (true projection, ray casting or label image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.frames import frame_index

# Outcomes of a run: "converged" is success, every other one a failure.
# "border_margin" comes from a refused plan only (core.plan.PLAN_STATUSES); "joint_limit"
# and "collision" from Drake runs only (the ideal loop has no arm).
RUN_STATUSES = ("converged", "fov_exit", "border_margin", "occluded", "feature_lost",
                "local_minimum", "unreachable", "joint_limit", "collision", "diverged",
                "timeout", "reconstruction_failed", "reconstruction_ambiguous")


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
        image_size_px: (width, height), to name the border a mark left by (optional);
        part_names: the parts' names, to name the part hiding a mark (optional).
        collision_clearance_m: a frame whose clearance (the arm's smallest signed distance
            to anything, :meth:`check`) is below this ends the run with "collision"
            (None: no arm, never).
    """

    s_star: np.ndarray
    path_duration_s: float
    converged_error_px: float
    converged_hold_s: float
    timeout_s: float
    divergence_distance_m: float
    period_s: float
    image_size_px: tuple[float, float] | None = None
    part_names: tuple[str, ...] = ()
    collision_clearance_m: float | None = None
    _held_s: float = 0.0

    def check(self, t_s, s, found, outside, hidden, distance_m, *, touching=None,
              partly_hidden=None, view=None, clearance=None):
        """(status, message) after the frame at t_s, or (None, "") to go on.

        The run stops when the arm comes closer to something than collision_clearance_m
        ("collision", before anything else: the motion itself is at fault), when a mark is
        not found, or the ground truth says it is outside the image or hidden
        (:func:`lost_status`: one definition for both loops).

        Args:
            s: (n, 2) extracted features (NaN where not found); found: (n,) bool.
            outside: (n,) ground truth: the mark's centre is outside the image (a mark
                behind the camera is outside).
            hidden: (n,) ground truth: the mark is hidden.
            distance_m: camera to target origin.
            touching, partly_hidden: (n,) the mark's disk touches the border / is partly
                hidden (default: outside / hidden), to explain a lost mark.
            view: the true camera's View of the frame (optional), to say in the message
                which border, which part, how small.
            clearance: (distance_m, name_A, name_B) the arm's smallest signed distance
                to anything (m; <= 0 touching or overlapping) and the two geometries'
                names, the arm's first (e.g.
                :class:`ivs_drake.drake.systems.clearance_monitor.Clearance`); None: not
                watched.
        """
        if clearance is not None and self.collision_clearance_m is not None:
            distance, name_A, name_B = clearance
            if distance < self.collision_clearance_m:
                return "collision", f"{self._when(t_s)}: " + collision_message(
                    distance, name_A, name_B, self.collision_clearance_m)
        status, message = lost_status(
            found, outside, hidden, touching=touching, partly_hidden=partly_hidden, view=view,
            image_size_px=self.image_size_px, part_names=self.part_names)
        if status is not None:
            return status, f"{self._when(t_s)}: {message}"
        if not math.isfinite(distance_m):
            return "diverged", f"{self._when(t_s)}: the camera's pose is not finite"
        if distance_m > self.divergence_distance_m:
            return "diverged", (f"{self._when(t_s)}: the camera ran away ({distance_m:.2f} m "
                                f"from the target, the limit "
                                f"{self.divergence_distance_m:.2f} m)")
        error = rms_error_px(s, self.s_star)
        if t_s >= self.path_duration_s and error < self.converged_error_px:
            self._held_s += self.period_s
            if self._held_s > self.converged_hold_s:
                return "converged", f"t = {t_s:.2f} s: error {error:.3f} px RMS"
        else:
            self._held_s = 0.0
        if t_s > self.path_duration_s + self.timeout_s:
            return "timeout", (f"{self._when(t_s)}: error {error:.2f} px RMS, not converged "
                               f"{self.timeout_s} s after the end of the path")
        return None, ""

    @classmethod
    def for_task(cls, control, camera, part_names, s_star, path_duration_s: float,
                 distance0_m: float, collision_clearance_m: float | None = None
                 ) -> Supervisor:
        """The supervisor of a run: ``control`` (a scenario's ControlConfig: convergence
        test, timeout, divergence factor), ``camera`` (its PinholeCameraConfig: video period,
        image size), the parts' names, the goal image s* (n, 2), the end of the planned
        path (0 s without one), the camera's initial distance to the target (m) and the
        arm's collision clearance (m; robot.collision_clearance_m, None without an arm)."""
        return cls(np.asarray(s_star, dtype=float), path_duration_s,
                   control.converged_error_px, control.converged_hold_s, control.timeout_s,
                   control.divergence_factor * distance0_m, camera.period_s,
                   (camera.width_px, camera.height_px), tuple(part_names),
                   collision_clearance_m)

    @property
    def frame_budget(self) -> int:
        """Frames a run may last: every run ends (converged or timeout) before the last."""
        return int(np.ceil((self.path_duration_s + self.timeout_s) / self.period_s)) + 2

    @property
    def expected_end_s(self) -> float | None:
        """When a run converging on time ends (the path's end plus the hold; None without
        a planned path)."""
        return self.path_duration_s + self.converged_hold_s if self.path_duration_s > 0 \
            else None

    def _when(self, t_s: float) -> str:
        return f"t = {t_s:.2f} s (frame {frame_index(t_s, self.period_s)})"


def collision_message(distance_m: float, name_A: str, name_B: str,
                      clearance_m: float) -> str:
    """'camera_link within 0.0030 m of target/P2_plate (clearance 0.005 m)', or
    'camera_link overlaps target/P2_plate by 0.0020 m (...)' for a negative distance."""
    if distance_m < 0:
        return (f"{name_A} overlaps {name_B} by {-distance_m:.4f} m (clearance "
                f"{clearance_m:g} m)")
    return f"{name_A} within {distance_m:.4f} m of {name_B} (clearance {clearance_m:g} m)"


def lost_status(found, outside, hidden, *, touching=None, partly_hidden=None, view=None,
                image_size_px=None, part_names=()) -> tuple[str | None, str]:
    """(status, message) of a frame where a mark is lost, outside or hidden, else
    (None, ""): the definitions of both loops and of the first image.

    "fov_exit" when a mark outside the image (or behind the camera), or a lost mark
    touching the border, explains it; else "occluded" when a mark hidden, or a lost mark
    partly hidden, does; else "feature_lost" (e.g. a disk seen so obliquely, or so small,
    that no blob is kept). Arguments as :meth:`Supervisor.check`'s.
    """
    lost = ~np.asarray(found, dtype=bool)
    outside, hidden = np.asarray(outside, dtype=bool), np.asarray(hidden, dtype=bool)
    if not (lost.any() or outside.any() or hidden.any()):
        return None, ""
    touching = outside if touching is None else np.asarray(touching, dtype=bool) | outside
    partly = hidden if partly_hidden is None else np.asarray(partly_hidden, dtype=bool) | hidden
    at_border = outside | (touching & lost)
    if at_border.any():
        return "fov_exit", (f"marks {_ids(at_border)} left the image"
                            + _details(at_border, _border_of(view, image_size_px)))
    occluded = hidden | (partly & lost)
    if occluded.any():
        return "occluded", f"marks {_ids(occluded)} hidden" + _details(
            occluded, _hider_of(view, part_names))
    return "feature_lost", f"marks {_ids(lost)} not found" + _details(lost, _smallness_of(view))


def _details(mask, describe) -> str:
    """' (7: by P1; 8: by P2)' from describe(j) -> str ('' to say nothing of mark j)."""
    if describe is None:
        return ""
    parts = [f"{j + 1}: {text}" for j in np.flatnonzero(mask) if (text := describe(j))]
    return f" ({'; '.join(parts)})" if parts else ""


def _border_of(view, image_size_px):
    """Which border mark j crossed (or 'behind the camera'), from the true projection."""
    if view is None:
        return None

    def describe(j):
        if not view.depth[j] > 0:
            return "behind the camera"
        if image_size_px is None or not np.all(np.isfinite(view.uv[j])):
            return ""
        (u, v), (width, height) = view.uv[j], image_size_px
        gaps = {"left": u, "right": width - u, "top": v, "bottom": height - v}
        side = min(gaps, key=gaps.get)
        return f"{side} border, centre {gaps[side]:.1f} px inside" if gaps[side] >= 0 else \
            f"{side} border, centre {-gaps[side]:.1f} px beyond it"
    return describe


def _hider_of(view, part_names):
    """Which part hides mark j (ray casting), when the view says."""
    if view is None or not len(part_names):
        return None

    def describe(j):
        k = int(view.hidden_by[j])
        return f"by {part_names[k]}" if 0 <= k < len(part_names) else ""
    return describe


def _smallness_of(view):
    """Why a mark in the image, not hidden, may yield no blob: its disk's image."""
    if view is None:
        return None

    def describe(j):
        angle = np.degrees(np.arccos(np.clip(view.view_cos[j], -1.0, 1.0)))
        return (f"its disk {view.area_px[j]:.1f} px^2 in the image, seen {angle:.1f} deg "
                f"from its plate's normal")
    return describe


def null_non_finite(tree, path: str = "") -> list[str]:
    """Replace, in place, every NaN or infinite float of a tree of dicts and lists (a
    run's metrics) by None (JSON has neither); the dotted paths of those replaced."""
    found = []
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) \
        if isinstance(tree, list) else ()
    for key, value in items:
        where = f"{path}[{key}]" if isinstance(tree, list) else \
            (f"{path}.{key}" if path else str(key))
        if isinstance(value, (dict, list)):
            found += null_non_finite(value, where)
        elif isinstance(value, (float, np.floating)) and not math.isfinite(value):
            tree[key] = None
            found.append(where)
    return found


def honest_metrics(metrics: dict) -> dict:
    """A run's metrics (:func:`ivs_drake.report.metrics.run_metrics`) made finite: a NaN or
    infinite figure (e.g. a twist that overflowed) becomes null, its path listed in
    ``run.non_finite``, and a "converged" run with one is "diverged" (its message says
    which figures): a run whose figures are not numbers did not succeed. Returns
    ``metrics``, changed in place."""
    bad = null_non_finite(metrics)
    run = metrics.get("run")
    if bad and isinstance(run, dict):
        run["non_finite"] = bad
        shown = ", ".join(bad[:4]) + (f" and {len(bad) - 4} more" if len(bad) > 4 else "")
        if run.get("status") == "converged":
            run["status"] = "diverged"
            run["message"] = f"figures not finite (NaN or infinite): {shown}"
    return metrics


def rms_error_px(s, s_star) -> float:
    """RMS over the marks of |s_j - s*_j| (pixels), s and s* (n, 2); marks not found (NaN
    in s) are left out; NaN when none is found. The supervisor's convergence test (every
    mark found) and RunResult.final_error_px (the last frame) are this one definition."""
    d = np.asarray(s, dtype=float) - s_star
    # |s_j - s*_j| and their mean square with the ufuncs np.linalg.norm and np.mean call
    # (the same numbers), without their Python wrappers: this runs at every frame.
    error = np.sqrt(np.add.reduce(d * d, axis=-1))
    if not np.isfinite(error).all():
        error = error[np.isfinite(error)]
    return math.sqrt(np.add.reduce(error * error) / error.size) if error.size else np.nan


def _ids(mask) -> list[int]:
    """1-based mark numbers (the paper's) of a boolean mask over 0-based indices."""
    return [int(i) + 1 for i in np.flatnonzero(mask)]
