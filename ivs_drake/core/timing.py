"""The timing law: C2 image trajectories through the planned features (paper sec. 4),
started and ended at rest (docs/method.md sec. 6).

The planner returns discrete features s_k and depth ratios rho_k at the configurations
Y_k. The paper's timing law places them at path times u_k spaced proportionally to the
camera displacement::

    Delta u_{k+1} = Delta u_k |Y_{k+2} - Y_{k+1}| / |Y_{k+1} - Y_k|,   Delta u_0 = T

i.e. Delta u_k = T |Y_{k+1} - Y_k| / |Y_1 - Y_0|, and fits natural cubic splines (C2)
S(u), R(u) through them: a constant speed in Y. Followed as is (u = t) the camera would
jump from rest to that speed in one period and stop from it in one. A time scaling u(t)
(:class:`TimeScaling`: du/dt rises from 0 to 1 over a ramp, stays 1, falls back to 0;
u is C2) gives s*(t) = S(u(t)), rho*(t) = R(u(t)): still C2, the knot spacing unchanged
between the ramps, and ds*/dt = d2s*/dt2 = 0 at both ends. After the last time the
trajectory holds the final (desired) features with zero velocity: the hand-over to the
final regulation is continuous in velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ._checks import as_finite_array, check_positive_scalar
from .frames import frame_index
from .servo_law import Reference

#: Default duration of the time scaling's start and end ramps (seconds): the camera starts
#: from rest and stops at rest over this time (docs/method.md sec. 6).
RAMP_S = 1.0


@dataclass(frozen=True)
class TimeScaling:
    """The path time u(t) of the physical time t: rest to cruise, cruise, cruise to rest.

    u is the time of the paper's timing law (knots spaced in proportion to the camera
    displacement, constant speed in Y). Over the first and the last ramp_s seconds the
    rate du/dt goes from 0 to the cruise rate c and back along h(x) = 3 x^2 - 2 x^3 (zero
    slope at both ends), constant c in between: u(t) is C2, du/dt and d2u/dt2 are 0 at
    both ends. c = 1 (the paper's speed) when the path time U >= ramp_s, else U / ramp_s
    (a short path: two ramps, no cruise, the acceleration kept below the long paths').
    Duration D = U / c + ramp_s.

    Attributes:
        path_duration_s: U, the last knot's path time (>= 0). ramp_s: >= 0 (0: u = t).
    """

    path_duration_s: float
    ramp_s: float

    @property
    def rate(self) -> float:
        """The cruise rate c = du/dt between the ramps."""
        if self.ramp_s <= 0 or self.path_duration_s >= self.ramp_s:
            return 1.0
        return self.path_duration_s / self.ramp_s

    @property
    def duration_s(self) -> float:
        """D = U / c + ramp_s, the physical time of the path's end."""
        if self.ramp_s <= 0:
            return float(self.path_duration_s)
        return self.path_duration_s / self.rate + self.ramp_s if self.path_duration_s > 0 \
            else 0.0

    def u(self, t, order: int = 0):
        """u(t) (order 0), du/dt (1) or d2u/dt2 (2) at t (scalar or array), t clamped to
        [0, D] for order 0 and the derivatives zero outside it.

        A scalar t gives a float, in scalar arithmetic (the loops call this several times
        a video frame); an array gives an array.
        """
        if order not in (0, 1, 2):
            raise ValueError(f"order must be 0, 1 or 2, got {order}")
        U, Ta, D = self.path_duration_s, self.ramp_s, self.duration_s
        if Ta <= 0 or D <= 0:
            t = np.asarray(t, dtype=float)
            return (np.clip(t, 0.0, U) if order == 0 else
                    np.where((t >= 0) & (t <= U), 1.0 if order == 1 else 0.0, 0.0))
        if isinstance(t, float | int):  # also np.float64; other scalars take the array path
            t = float(t)
            if order > 0 and not 0.0 <= t <= D:
                return 0.0
            tc = min(max(t, 0.0), D)
            up, down = tc < Ta, tc > D - Ta
            x = tc / Ta if up else (D - tc) / Ta if down else 1.0
            on_up, on_down, cruising = self._pieces(tc, x, order)
            return on_up if up else on_down if down else cruising
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, 0.0, D)
        up, down = tc < Ta, tc > D - Ta
        x = np.where(up, tc / Ta, np.where(down, (D - tc) / Ta, 1.0))
        on_up, on_down, cruising = self._pieces(tc, x, order)
        value = np.where(up, on_up, np.where(down, on_down, cruising))
        return value if order == 0 else np.where((t >= 0) & (t <= D), value, 0.0)

    def _pieces(self, tc, x, order: int):
        """The order-th derivative of u on the start ramp, the end ramp and the cruise, at
        the clamped time tc with x = tc / Ta, (D - tc) / Ta (the ramps) or 1 (floats or
        arrays)."""
        c, Ta = self.rate, self.ramp_s
        if order == 0:
            ramp = c * Ta * (x**3 - x**4 / 2)
            return ramp, self.path_duration_s - ramp, c * (tc - Ta / 2)
        if order == 1:
            rate = c * (3 * x**2 - 2 * x**3)
            return rate, rate, c
        acceleration = c * (6 * x - 6 * x**2) / Ta
        return acceleration, -acceleration, 0.0

    def t_of_u(self, u) -> np.ndarray:
        """The physical times (array) at which the path time reaches u (the inverse of
        :meth:`u` on [0, U], by bisection: u(t) is strictly increasing inside)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, self.path_duration_s)
        lo, hi = np.zeros_like(u), np.full_like(u, self.duration_s)
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            below = self.u(mid) < u
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return 0.5 * (lo + hi)


@dataclass(frozen=True)
class ImageTrajectory:
    """s*(t) (n, 2) pixels, ds*/dt (n, 2) pixels/s and rho*(t) (n,), for t in seconds.

    s*(t) = S(u(t)): natural cubic splines S, R in the path time u of the timing law, and
    the time scaling u(t) (:class:`TimeScaling`) that starts and ends at rest.

    Attributes:
        times_s: (N,) the physical times of the knots, t_0 = 0, t_N = duration_s.
        path_times_s: (N,) the knots' path times u_k (the paper's timing law).
        s_spline: natural cubic spline in u of the flattened features, values (N, 2n).
        rho_spline: natural cubic spline in u of rho, values (N, n).
        scaling: the time scaling u(t).
    """

    times_s: np.ndarray
    path_times_s: np.ndarray
    s_spline: CubicSpline
    rho_spline: CubicSpline
    scaling: TimeScaling

    @property
    def duration_s(self) -> float:
        """Time t_N of the last knot, in seconds (the path at rest again)."""
        return float(self.times_s[-1])

    def s_star(self, t: float) -> np.ndarray:
        """Desired pixel features (n, 2) at time t (held constant outside [0, t_N])."""
        return self.s_spline(float(self.scaling.u(t))).reshape(-1, 2)

    def s_star_dot(self, t: float) -> np.ndarray:
        """ds*/dt (n, 2), pixels/s; zero at both ends, after the end of the path and
        before 0."""
        return self._s_star_dot_at(t, float(self.scaling.u(t)))

    def _s_star_dot_at(self, t: float, u: float) -> np.ndarray:
        """:meth:`s_star_dot` at t, given u = u(t)."""
        if t < 0.0 or t > self.duration_s:
            return np.zeros((self.s_spline.c.shape[-1] // 2, 2))
        return (self.s_spline(u, 1) * float(self.scaling.u(t, 1))).reshape(-1, 2)

    def s_star_ddot(self, t: float) -> np.ndarray:
        """d2s*/dt2 (n, 2), pixels/s^2 = S''(u) u'^2 + S'(u) u''; zero at both ends."""
        if t < 0.0 or t > self.duration_s:
            return np.zeros_like(self.s_star(0.0))
        u, du, ddu = (float(self.scaling.u(t, k)) for k in range(3))
        return (self.s_spline(u, 2) * du**2 + self.s_spline(u, 1) * ddu).reshape(-1, 2)

    def rho_star(self, t: float) -> np.ndarray:
        """Desired depth ratios rho*_j(t) = Z_j / d* (n,)."""
        return self.rho_spline(float(self.scaling.u(t)))

    def reference(self, t: float) -> Reference:
        """s*(t), ds*/dt and rho*(t) together: what the tracking law follows at t (the
        values of :meth:`s_star`, :meth:`s_star_dot`, :meth:`rho_star`, the time scaling
        evaluated once)."""
        u = float(self.scaling.u(t))
        return Reference(self.s_spline(u).reshape(-1, 2), self._s_star_dot_at(t, u),
                         self.rho_spline(u))


class SampledReference:
    """An :class:`ImageTrajectory`'s reference at the video times t_k = k T, evaluated once
    (a run's loop asks for it at every frame; both loops hold the camera's command over
    T, so these are the only times they ask).

    :meth:`reference` returns the value ImageTrajectory.reference(t) returns, bit for bit:
    from the table when t is a video time k T exactly (k an integer, t = k * T as the loops
    compute it: a memo of those times, so not :func:`ivs_drake.core.frames.is_frame_time`'s
    tolerance), the final hold after the end of the path, the trajectory's own evaluation
    at any other time.

    Args:
        trajectory: the timed plan.
        period_s: the video period T (s, > 0).
    """

    def __init__(self, trajectory: ImageTrajectory, period_s: float):
        self.trajectory = trajectory
        self.period_s = check_positive_scalar(period_s, "period_s")
        times = [k * self.period_s
                 for k in range(int(trajectory.duration_s // self.period_s) + 1)]
        # The scalar time scaling, as ImageTrajectory.reference evaluates it.
        u = np.array([float(trajectory.scaling.u(t)) for t in times])
        du = np.array([float(trajectory.scaling.u(t, 1)) for t in times])
        s_star = trajectory.s_spline(u).reshape(len(times), -1, 2)
        s_star_dot = (trajectory.s_spline(u, 1) * du[:, None]).reshape(s_star.shape)
        rho_star = trajectory.rho_spline(u)
        for table in (s_star, s_star_dot, rho_star):
            table.flags.writeable = False  # the Reference entries share them
        self._table = [Reference(*rows) for rows in zip(s_star, s_star_dot, rho_star)]
        self._end = trajectory.reference(np.nextafter(trajectory.duration_s, np.inf))

    @property
    def references(self) -> tuple[Reference, ...]:
        """Every reference a loop asks for at a video time: the table's, then the final
        hold (e.g. for :meth:`ivs_drake.core.servo_law.ServoLaw.prepare`)."""
        return (*self._table, self._end)

    def reference(self, t: float) -> Reference:
        """The reference at t (s): ImageTrajectory.reference(t)."""
        k = frame_index(t, self.period_s)
        if 0 <= k < len(self._table) and k * self.period_s == t:  # a memo: exact times only
            return self._table[k]
        return self._end if t > self.trajectory.duration_s else self.trajectory.reference(t)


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


def timing_law(Y, s, rho, period_s: float, ramp_s: float = RAMP_S) -> ImageTrajectory:
    """Fit the C2 image trajectories of sec. 4 to a planned path, started and ended at rest.

    Args:
        Y: (N, 6) planned configurations [t; theta*u] (Y_N = 0 at the goal).
        s: (N, n, 2) predicted pixel features at each Y_k.
        rho: (N, n) predicted depth ratios Z_jk / d*.
        period_s: Delta u_0 = T, the path time given to the first step (e.g. the video
            period); with a constant step every Delta u_k = T.
        ramp_s: duration of the start and end ramps of the time scaling (>= 0; 0: the
            paper's law as is, which starts and stops at the cruise speed).
    """
    if not (np.isfinite(ramp_s) and ramp_s >= 0):
        raise ValueError(f"ramp_s must be finite and >= 0, got {ramp_s}")
    path_times = knot_times(Y, period_s)
    s = as_finite_array(s, "s", (path_times.size, None, 2))
    rho = as_finite_array(rho, "rho", (path_times.size, s.shape[1]))
    scaling = TimeScaling(float(path_times[-1]), float(ramp_s))
    times = scaling.t_of_u(path_times)
    times[0], times[-1] = 0.0, scaling.duration_s
    return ImageTrajectory(
        times_s=times,
        path_times_s=path_times,
        s_spline=CubicSpline(path_times, s.reshape(path_times.size, -1), bc_type="natural"),
        rho_spline=CubicSpline(path_times, rho, bc_type="natural"),
        scaling=scaling,
    )


def hold_trajectory(s, rho) -> ImageTrajectory:
    """The trajectory of a task already at its goal: s*(t) = s (n, 2) pixels and rho*(t) =
    rho (n,) at every t, ds*/dt = 0 (duration 0: the final regulation from the start)."""
    s = as_finite_array(s, "s", (None, 2))
    rho = as_finite_array(rho, "rho", (s.shape[0],))
    knots = np.array([0.0, 1.0])  # two equal knots: a constant spline
    return ImageTrajectory(
        times_s=np.zeros(2), path_times_s=knots,
        s_spline=CubicSpline(knots, np.stack([s.ravel()] * 2), bc_type="natural"),
        rho_spline=CubicSpline(knots, np.stack([rho] * 2), bc_type="natural"),
        scaling=TimeScaling(0.0, 0.0))
