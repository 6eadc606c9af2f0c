"""The timing law: C2 image trajectories through the planned features (paper sec. 4).

The planner returns discrete features s_k and depth ratios rho_k at the configurations
Y_k. The timing law places them at times t_k spaced proportionally to the camera
displacement (docs/method.md sec. 6)::

    Delta t_{k+1} = Delta t_k |Y_{k+2} - Y_{k+1}| / |Y_{k+1} - Y_k|,   Delta t_0 = T

i.e. Delta t_k = T |Y_{k+1} - Y_k| / |Y_1 - Y_0|, and fits natural cubic splines (C2,
zero second derivative at both ends) s*(t), rho*(t) through them. After the last time
the trajectory holds the final (desired) features with zero velocity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ._checks import as_finite_array


@dataclass(frozen=True)
class ImageTrajectory:
    """s*(t) (n, 2) pixels, ds*/dt (n, 2) pixels/s and rho*(t) (n,), for t in seconds.

    Attributes:
        times_s: (N,) the knot times t_k, t_0 = 0.
        s_spline: natural cubic spline of the flattened features, values (N, 2n).
        rho_spline: natural cubic spline of rho, values (N, n).
    """

    times_s: np.ndarray
    s_spline: CubicSpline
    rho_spline: CubicSpline

    @property
    def duration_s(self) -> float:
        """Time t_N of the last knot, in seconds."""
        return float(self.times_s[-1])

    def _clamp(self, t: float) -> float:
        return float(np.clip(t, 0.0, self.duration_s))

    def s_star(self, t: float) -> np.ndarray:
        """Desired pixel features (n, 2) at time t (held constant outside [0, t_N])."""
        return self.s_spline(self._clamp(t)).reshape(-1, 2)

    def s_star_dot(self, t: float) -> np.ndarray:
        """ds*/dt (n, 2), pixels/s; zero after the end of the path and before 0."""
        if t < 0.0 or t > self.duration_s:
            return np.zeros_like(self.s_star(0.0))
        return self.s_spline(t, 1).reshape(-1, 2)

    def rho_star(self, t: float) -> np.ndarray:
        """Desired depth ratios rho*_j(t) = Z_j / d* (n,)."""
        return self.rho_spline(self._clamp(t))


def knot_times(Y, period_s: float) -> np.ndarray:
    """Times t_k (N,) of the configurations Y (N, 6) by the timing law of sec. 4.

    Raises ValueError when two consecutive configurations coincide (a zero step has no
    time) or period_s is not > 0.
    """
    Y = as_finite_array(Y, "Y", (None, 6))
    if not period_s > 0:
        raise ValueError(f"period_s must be > 0, got {period_s}")
    if Y.shape[0] < 2:
        raise ValueError(f"the timing law needs at least 2 configurations, got {Y.shape[0]}")
    steps = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    if np.any(steps <= 0):
        raise ValueError(f"Y has repeated consecutive configurations at {np.flatnonzero(steps <= 0)}")
    return np.concatenate([[0.0], np.cumsum(period_s * steps / steps[0])])


def timing_law(Y, s, rho, period_s: float) -> ImageTrajectory:
    """Fit the C2 image trajectories of sec. 4 to a planned path.

    Args:
        Y: (N, 6) planned configurations [t; theta*u] (Y_N = 0 at the goal).
        s: (N, n, 2) predicted pixel features at each Y_k.
        rho: (N, n) predicted depth ratios Z_jk / d*.
        period_s: Delta t_0 = T, the time given to the first step (e.g. the video
            period); with a constant step every Delta t_k = T.
    """
    times = knot_times(Y, period_s)
    s = as_finite_array(s, "s", (times.size, None, 2))
    rho = as_finite_array(rho, "rho", (times.size, s.shape[1]))
    return ImageTrajectory(
        times_s=times,
        s_spline=CubicSpline(times, s.reshape(times.size, -1), bc_type="natural"),
        rho_spline=CubicSpline(times, rho, bc_type="natural"),
    )
