"""The record and outcome of a servoing run, whatever ran it (ideal loop or Drake)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..core.laws import law_spec
from .planning import PlannedTask
from .supervisor import rms_error_px


@dataclass
class RunLog:
    """Per-frame record of a run (F frames, n marks, P guarded pairs).

    t_s (F,); s (F, n, 2) measured features; s_star (F, n, 2) the reference s*(t),
    s_star_dot (F, n, 2) its time derivative ds*/dt (px/s) and rho_star (F, n) the depth
    ratios rho*(t) = Z / d* the law was given (the goal image held, at rest, ones, for a law
    that tracks no plan); T_c (F, 6) commanded twist [v; w] in C; p_TC (F, 3) camera position in the target
    frame and R_TC (F, 3, 3) its rotation (the nominal camera frame C, the one the robot
    moves: at the desired pose X_TC = X_TD); hidden (F, n) ground-truth occlusion;
    depth_m (F, n) the true depth Z of each mark in the true camera (m; negative behind it);
    margin_px (F, n) the true distance of each mark's projection to the image border
    (negative outside, -inf behind the camera) and border_margin_px (F,) its smallest;
    occlusion_distance_px (F, P) true image distance of each guarded mark to its part;
    q (F, 6), qdot (F, 6) the arm's joints in a Drake run (empty otherwise);
    clearance_m (F,) the arm's smallest signed distance to any other collision shape (m,
    +inf when none is within
    :data:`ivs_drake.drake.systems.clearance_monitor.CLEARANCE_RANGE_M`) and clearance_pair
    (F, 2) the names of that pair, the arm's first ('' when none), in a Drake run (empty
    otherwise);
    visible_fraction (F, n) label pixels of each mark over its expected area (rendered
    with scenario.truth.label_image; empty otherwise);
    view_angle_deg (F,) the largest angle between a mark's plate normal and the direction
    from the mark to the camera (90 degrees: seen edge-on, beyond: from behind).
    """

    t_s: list = field(default_factory=list)
    s: list = field(default_factory=list)
    s_star: list = field(default_factory=list)
    s_star_dot: list = field(default_factory=list)
    rho_star: list = field(default_factory=list)
    T_c: list = field(default_factory=list)
    p_TC: list = field(default_factory=list)
    R_TC: list = field(default_factory=list)
    hidden: list = field(default_factory=list)
    depth_m: list = field(default_factory=list)
    margin_px: list = field(default_factory=list)
    border_margin_px: list = field(default_factory=list)
    occlusion_distance_px: list = field(default_factory=list)
    view_angle_deg: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qdot: list = field(default_factory=list)
    clearance_m: list = field(default_factory=list)
    clearance_pair: list = field(default_factory=list)
    visible_fraction: list = field(default_factory=list)

    def add_frame(self, t_s: float, s, reference, X_TC, hidden, view) -> None:
        """Record one frame: the features s (n, 2), the law's reference (s*(t), ds*/dt,
        rho*(t): a :class:`~ivs_drake.core.servo_law.Reference`), the camera pose X_TC (4, 4),
        the ground-truth occlusion (n,) and the true camera's View (its depths, border
        margins, guarded distances and view angle)."""
        self.t_s.append(t_s)
        self.s.append(s)
        self.s_star.append(reference.s_star)
        self.s_star_dot.append(reference.s_star_dot)
        self.rho_star.append(reference.rho_star)
        self.p_TC.append(X_TC[:3, 3].copy())
        self.R_TC.append(X_TC[:3, :3].copy())
        self.hidden.append(hidden)
        self.depth_m.append(view.depth)
        self.margin_px.append(view.margin_px)
        self.border_margin_px.append(view.margin_px.min())
        self.occlusion_distance_px.append(view.occlusion_distance_px)
        self.view_angle_deg.append(view.view_angle_deg)

    def arrays(self) -> dict:
        """The log as numpy arrays."""
        return {name: np.asarray(value) for name, value in vars(self).items()}


@dataclass(frozen=True)
class RunResult:
    """Status and record of one closed-loop run."""

    status: str
    message: str
    controller: str
    task: PlannedTask | None
    log: dict
    wall_time_s: float
    s_goal: np.ndarray | None = None  # the desired image s* (n, 2), taught by showing
    loop_time_s: float = 0.0  # wall time of the video-rate loop alone (no set-up, no plan)
    joint_limits_rad: tuple | None = None  # (q_min (6,), q_max (6,)) of the arm, Drake runs
    images: dict | None = None  # rendered runs: {"first", "last"} RGBA (H, W, 4) uint8 frames

    @property
    def ok(self) -> bool:
        return self.status == "converged"

    @property
    def final_marks_found(self) -> int:
        """How many marks were found in the last frame (0 without a frame)."""
        if not len(self.log["s"]):
            return 0
        return int(np.all(np.isfinite(self.log["s"][-1]), axis=1).sum())

    @property
    def final_error_px(self) -> float:
        """RMS over the marks found in the last frame of |s_j - s*_j| (s* the desired
        image); marks not found (NaN features) are left out. NaN without a frame, a goal
        image or any mark found. metrics.json's ``run.final_error_px`` is this value."""
        if not len(self.log["s"]) or self.s_goal is None:
            return np.nan
        return rms_error_px(self.log["s"][-1], self.s_goal)

    @property
    def tracked_trajectory(self) -> bool:
        """True when the controller tracked a planned trajectory s*(t) (a law that tracks
        a plan, the planned law, with a timed plan); classic IBVS and PBVS regulate to s*
        and track nothing."""
        return (law_spec(self.controller).tracks_plan and self.task is not None
                and self.task.trajectory is not None)

    @property
    def max_tracking_error_px(self) -> float:
        """Largest |s_j(t) - s*_j(t)| of any found mark at any frame (the paper's Fig. 7e),
        s*(t) the planned trajectory. NaN when no trajectory was tracked
        (:attr:`tracked_trajectory`: a classic law's s - s* is its regulation error, not
        a tracking error), without a frame or without any mark found. metrics.json's
        ``run.max_tracking_error_px`` is this value."""
        if not len(self.log["s"]) or not self.tracked_trajectory:
            return np.nan
        error = np.linalg.norm(np.asarray(self.log["s"], dtype=float)
                               - np.asarray(self.log["s_star"], dtype=float), axis=2)
        error = error[np.isfinite(error)]
        return float(error.max()) if error.size else np.nan


class RunRecorder:
    """Collects the log of a run and turns it into a RunResult with its wall time."""

    def __init__(self, controller: str):
        self.controller, self.log = controller, RunLog()
        self.s_goal: np.ndarray | None = None
        self.joint_limits_rad: tuple | None = None
        self.images: dict | None = None
        self._start = time.perf_counter()
        self._loop_start: float | None = None

    def loop_starts(self) -> None:
        """Mark the start of the video-rate loop (after set-up and planning)."""
        self._loop_start = time.perf_counter()

    def finish(self, status: str, message: str, task: PlannedTask | None = None) -> RunResult:
        now = time.perf_counter()
        loop_s = now - self._loop_start if self._loop_start is not None else 0.0
        return RunResult(status, message, self.controller, task, self.log.arrays(),
                         now - self._start, self.s_goal, loop_s, self.joint_limits_rad,
                         self.images)
