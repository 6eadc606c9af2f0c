"""The global stage's found path made short and smooth (:mod:`.global_planner`, steps 2-3):
random shortcuts, the path resampled at stage one's step, then smoothed where it stays valid.

Y = [t; theta*u] (t = p_DC / d*, theta*u of R_DC); a path is (N, 6), judged by a
:class:`.path_constraints.PathConstraints` (the image constraints and the robot's test).
"""

from __future__ import annotations

import numpy as np


def refine(path, constraints, rng, eps: float, *, shortcut_attempts: int,
           smoothing_passes: int):
    """The path (N, 6) shortened by shortcut_attempts random shortcuts, resampled at eps,
    smoothed by smoothing_passes passes (rng: the search's generator); returns (Y (M, 6),
    stats)."""
    length0 = _length(path)
    path = list(path)
    for _ in range(shortcut_attempts):
        if len(path) < 3:
            break
        i, j = sorted(rng.choice(len(path), size=2, replace=False))
        if j - i >= 2 and constraints.segment_ok(path[i], path[j]):
            path = path[:i + 1] + path[j:]
    path = np.array(path)
    length1 = _length(path)
    Y = resample(path, eps)
    smoothed = _smooth(Y, constraints, smoothing_passes, robot=False)
    if not constraints.robot_ok(smoothed).all():  # smoothed into the robot's limits
        smoothed = _smooth(Y, constraints, smoothing_passes)
    check = constraints.check_path(smoothed)
    if check.ok:
        Y = resample(smoothed, eps)
        if not constraints.check_path(Y).ok:
            Y = smoothed
    stats = {"rrt_length": length0, "shortcut_length": length1, "length": _length(Y),
             "smoothed": bool(check.ok)}
    return Y, stats


def _smooth(Y, constraints, passes: int, robot: bool = True) -> np.ndarray:
    """Move each interior point halfway toward its neighbours' mean, where still valid
    (``robot``: by the robot's test too, else by the image constraints alone)."""
    Y = Y.copy()
    for _ in range(passes):
        target = Y.copy()
        target[1:-1] = 0.5 * Y[1:-1] + 0.25 * (Y[:-2] + Y[2:])
        ok = constraints.feasible(target, robot=robot)
        ok[[0, -1]] = False
        Y[ok] = target[ok]
    return Y


def _length(Y) -> float:
    return float(np.linalg.norm(np.diff(Y, axis=0), axis=1).sum())


def resample(Y, eps: float) -> np.ndarray:
    """The polyline Y (N, 6) resampled at arc-length steps of at most eps (ends kept)."""
    Y = np.asarray(Y, dtype=float)
    seg = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    Y, seg = Y[keep], seg[seg > 1e-12]
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return Y[:1]
    n = max(int(np.ceil(s[-1] / eps)), 1)
    grid = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack([np.interp(grid, s, Y[:, k]) for k in range(6)])
