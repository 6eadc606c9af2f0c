"""Closed-form inverse kinematics of a UR-type arm: the eight joint solutions of camera
poses, vectorized over the poses (pure numpy).

The arm has six revolute joints and standard Denavit-Hartenberg steps
T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) of the UR family's shape

    d = (d1, 0, 0, d4, d5, d6),  a = (0, a2, a3, 0, 0, 0),
    alpha = (pi/2, 0, 0, pi/2, -pi/2, 0):

the shoulder-lift, elbow and wrist-1 axes are parallel (z1), the wrist-2 axis z4 is normal
to them and to the wrist-3 axis z5 = z6. O_i is the origin of DH frame i: O1 the shoulder,
O3 the wrist-1 centre, O4 the wrist-2 centre, O5 the wrist-3 centre, O6 the flange. Frame 0
(the base) is at X_W0 in the world W; the camera frame C is fixed on the flange at X_6C.

The solution (the known closed form of this family, e.g. Hawkins 2013), in frame 0, from the
flange pose X_06 = X_0W X_WC X_C6 = [x6 y6 z6 | p6]:

1. Shoulder pan q1: O5 = p6 - d6 z6 lies d4 along z1 = (sin q1, -cos q1, 0), so
   sin(q1 - psi) = d4 / r with (r, psi) the polar coordinates of O5's horizontal part:
   q1 = psi + pi/2 + s atan2(sqrt(r^2 - d4^2), d4), shoulder sign s = +-1. No solution
   where r < |d4| (O5 within d4 of the pan axis).
2. Wrist 2 q5: cos q5 = z1 . z6 and |sin q5| = |z1 x z6| = |(z6 . x1, z6 . z0)| with
   x1 = (cos q1, sin q1, 0): q5 = atan2(w |z1 x z6|, z1 . z6), wrist sign w = +-1. A wrist
   singularity where |sin q5| < WRIST_SINGULARITY_SIN: z6 parallel to z1, q4 and q6 not
   determined apart (no solution there).
3. Wrist 3 q6: z1 in frame 6 is (sin q5 cos q6, -sin q5 sin q6, cos q5), so
   q6 = atan2(-w z1 . y6, w z1 . x6).
4. The parallel axes' plane: x4 = cos q5 (cos q6 x6 - sin q6 y6) - sin q5 z6 and
   z4 = -sin q6 x6 - cos q6 y6 (the rows of R_46 = Rz(q5) Rx(-pi/2) Rz(q6)), O4 = O5 - d5 z4.
   In frame 1 (x1; y1 = z0) the wrist-1 centre O3 = O4 - d4 z1 is at (u, v) =
   (x1 . O4, O4_z - d1) from the shoulder, and q2 + q3 + q4 = atan2(x4 . z0, x4 . x1).
5. Elbow q3: u^2 + v^2 = a2^2 + a3^2 + 2 a2 a3 cos q3, q3 = e acos(.), elbow sign e = +-1
   (no solution beyond the reach, |cos q3| > 1); shoulder lift
   q2 = atan2(v, u) - atan2(a3 sin q3, a2 + a3 cos q3); wrist 1 q4 = (q2 + q3 + q4) - q2 - q3.

The eight solutions are ordered by their signs (shoulder, elbow, wrist): solution k has the
signs BRANCH_SIGNS[k], k = 4 [s = -1] + 2 [e = -1] + [w = -1]. A joint vector's branch
(:meth:`URInverseKinematics.branch_of`) follows from the joints alone: s = +1 when
x1 . (O5 - O1) = a2 cos q2 + a3 cos(q2 + q3) + d5 sin(q2 + q3 + q4) <= 0, e = +1 when
sin q3 >= 0, w = +1 when sin q5 >= 0. The solutions' joints are in [-pi, pi]. Their forward
kinematics gives the pose back to rounding everywhere; their joints are as accurate as the
pose determines them: to rounding far from the singularities, within a few eps over the
camera Jacobian's smallest singular value near one (along its singular direction).
"""

from __future__ import annotations

import numpy as np

from ._checks import as_finite_array, check_positive_scalar, check_rigid_poses
from .pose import invert_pose

#: The signs (shoulder s, elbow e, wrist w) of the eight solutions, (8, 3), in their order.
BRANCH_SIGNS = np.array([(s, e, w) for s in (1.0, -1.0) for e in (1.0, -1.0)
                         for w in (1.0, -1.0)])

#: |sin q5| below which the wrist is singular (q4 and q6 not determined apart): no solution.
WRIST_SINGULARITY_SIN = 1e-9

#: Slack on the bound |cos q3| <= 1 for a pose at the edge of the reach (the elbow straight).
_EDGE_TOL = 1e-12

_ALL = np.array([1.0, -1.0])


def wrap_angle(angle):
    """angle (rad) moved by whole turns into [-pi, pi]."""
    return angle - 2 * np.pi * np.round(angle / (2 * np.pi))


class URInverseKinematics:
    """The closed-form inverse kinematics of a UR-type arm (module docstring).

    Args (lengths in m, the standard DH parameters of the module docstring's shape):
        d1_m, a2_m, a3_m, d4_m, d5_m, d6_m: the arm's DH offsets (a2, a3 not 0).
        X_W0: (4, 4) the base (DH frame 0) in the world W.
        X_6C: (4, 4) the camera frame C in the flange (DH frame 6).
        q_min, q_max: (6,) the joints' position limits (rad), q_min < q_max.

    ValueError naming a bad argument.
    """

    def __init__(self, *, d1_m, a2_m, a3_m, d4_m, d5_m, d6_m, X_W0, X_6C, q_min, q_max):
        lengths = as_finite_array([d1_m, a2_m, a3_m, d4_m, d5_m, d6_m], "DH parameters", (6,))
        self.d1_m, self.a2_m, self.a3_m, self.d4_m, self.d5_m, self.d6_m = lengths.tolist()
        if self.a2_m == 0 or self.a3_m == 0:
            raise ValueError(f"a2_m and a3_m must not be 0, got {self.a2_m}, {self.a3_m}")
        for name, X in (("X_W0", X_W0), ("X_6C", X_6C)):
            check_rigid_poses(as_finite_array(X, name, (4, 4)), name)
        self.X_W0, self.X_6C = np.array(X_W0, dtype=float), np.array(X_6C, dtype=float)
        self._X_0W, self._X_C6 = invert_pose(self.X_W0), invert_pose(self.X_6C)
        self.q_min = as_finite_array(q_min, "q_min", (6,)).copy()
        self.q_max = as_finite_array(q_max, "q_max", (6,)).copy()
        if not (self.q_min < self.q_max).all():
            raise ValueError(f"q_min must be < q_max, got {self.q_min}, {self.q_max}")

    def solve(self, X_WC) -> tuple[np.ndarray, np.ndarray]:
        """The eight solutions of the camera poses X_WC (N, 4, 4) in W.

        Returns (Q (N, 8, 6) joints (rad, in [-pi, pi]) in BRANCH_SIGNS order, valid (N, 8)
        bool): invalid (NaN rows) where the pose is out of the branch's reach or the wrist
        is singular. ValueError when X_WC is not (N, 4, 4) finite rigid transforms.
        """
        Q, valid = self._solve(self._flange(X_WC), _ALL, _ALL, _ALL)
        order = (0, 1, 3, 2, 4)  # (N, s, w, e, 6) -> (N, s, e, w, 6): BRANCH_SIGNS order
        return (Q.transpose(order).reshape(len(Q), 8, 6),
                valid.transpose(order[:4]).reshape(len(Q), 8))

    def branch_of(self, q) -> int:
        """k in 0..7: the solution of :meth:`solve` that the joints q (6,) (rad) are
        (BRANCH_SIGNS[k] its signs (shoulder, elbow, wrist); a sign is +1 on the boundary)."""
        q = as_finite_array(q, "q", (6,))
        s, e, w = self._signs(q)
        return int(4 * (s < 0) + 2 * (e < 0) + (w < 0))

    def solve_branch(self, X_WC, q_ref, *, limit_margin_rad, checked: bool = True
                     ) -> tuple[np.ndarray, np.ndarray]:
        """The solution of the camera poses X_WC (N, 4, 4) on the branch of q_ref (6,)
        (:meth:`branch_of`), each joint moved by whole turns to the value nearest q_ref's
        within the limits (the nearest, or where only the turn the other way is within
        them, that one: a wrist 3.2 rad from q_ref's one way and 3.0 rad the other).

        Returns (q (N, 6) rad, NaN rows where unreachable, ok (N,) bool): ok where the
        branch reaches the pose and every joint is within [q_min + limit_margin_rad,
        q_max - limit_margin_rad]. ValueError for a bad X_WC or q_ref, or a
        limit_margin_rad not finite and >= 0; ``checked=False`` skips these checks, for
        inner loops whose poses are rigid by construction (a planner's samples).
        """
        if checked:
            q_ref = as_finite_array(q_ref, "q_ref", (6,))
            limit_margin_rad = check_positive_scalar(limit_margin_rad, "limit_margin_rad",
                                                     allow_zero=True)
        s, e, w = (np.array([sign]) for sign in self._signs(q_ref))
        Q, valid = self._solve(self._flange(X_WC, checked), s, w, e)
        low, high = self.q_min + limit_margin_rad, self.q_max - limit_margin_rad
        q = q_ref + wrap_angle(Q.reshape(-1, 6) - q_ref)
        turned = q - 2 * np.pi * np.sign(q - q_ref)  # the next nearest: a turn the other way
        q = np.where(((q < low) | (q > high)) & (turned >= low) & (turned <= high), turned, q)
        within = (q >= low) & (q <= high)
        return q, valid.reshape(-1) & within.all(axis=1)

    def wrist_distance_m(self, X_WC) -> np.ndarray:
        """(N, 2, 2) |O3 - O1| (m), the shoulder to wrist-1 centre distance the camera
        poses X_WC (N, 4, 4) need on each shoulder (s = +1, -1) and wrist (w = +1, -1)
        branch; NaN where O5 is within d4 of the pan axis or the wrist is singular. The
        branch reaches the pose where :meth:`elbow_angle_rad` of it is not NaN."""
        *_, u, v, _, valid = self._wrist(self._flange(X_WC), _ALL, _ALL)
        return np.where(valid, np.hypot(u, v), np.nan)

    def elbow_angle_rad(self, rho_m) -> np.ndarray:
        """|q3| (rad, 0: the elbow straight) at the shoulder to wrist-1 centre distances
        rho_m (any shape, m); NaN beyond the reach of the upper arm and forearm."""
        cos = (np.square(rho_m) - self.a2_m**2 - self.a3_m**2) / (2 * self.a2_m * self.a3_m)
        inside = np.abs(cos) <= 1 + _EDGE_TOL
        return np.where(inside, np.arccos(np.clip(cos, -1.0, 1.0)), np.nan)

    def _flange(self, X_WC, checked: bool = True) -> np.ndarray:
        """X_06 (N, 4, 4), the flange in frame 0, of the camera poses X_WC (checked first
        unless ``checked`` is False)."""
        if checked:
            X_WC = as_finite_array(X_WC, "X_WC", (None, 4, 4))
            check_rigid_poses(X_WC, "X_WC")
        return self._X_0W @ X_WC @ self._X_C6

    def _wrist(self, X_06, shoulders, wrists):
        """Steps 1-4 of the module docstring for the flange poses X_06 (N, 4, 4) and the
        shoulder and wrist signs (S,), (W,): q1 (N, S, 1), then (N, S, W) arrays q5, q6,
        (u, v) the wrist-1 centre in the shoulder's plane (m), q234 = q2 + q3 + q4, and
        valid (N, S, 1) bool. Only projections on x1, z1 and z0 are formed."""
        x6, y6, z6 = X_06[:, :3, 0], X_06[:, :3, 1], X_06[:, :3, 2]  # (N, 3)
        O5 = X_06[:, :3, 3] - self.d6_m * z6
        r2 = O5[:, 0] ** 2 + O5[:, 1] ** 2
        with np.errstate(invalid="ignore"):
            root = np.sqrt(r2 - self.d4_m**2)[:, None] * shoulders  # (N, S)
        # cos q1, sin q1 of q1 = psi + pi/2 + s atan2(|root|, d4), written out (no angle
        # summed: z1 to rounding, which the wrist's q6 divides by sin q5)
        c1 = -(O5[:, 1, None] * self.d4_m + O5[:, 0, None] * root) / r2[:, None]
        s1 = (O5[:, 0, None] * self.d4_m - O5[:, 1, None] * root) / r2[:, None]

        def on_x1(p):  # (N, S, 1): p (N, 3) . x1
            return (c1 * p[:, 0, None] + s1 * p[:, 1, None])[..., None]

        def on_z1(p):
            return (s1 * p[:, 0, None] - c1 * p[:, 1, None])[..., None]

        def on_z0(p):
            return p[:, 2, None, None]

        z6_x1 = on_x1(z6)
        sin5 = np.hypot(z6_x1, on_z0(z6))  # |sin q5|, (N, S, 1)
        c5, s5 = on_z1(z6), wrists * sin5  # (N, S, 1), (N, S, W)
        x6_z1, y6_z1 = on_z1(x6), on_z1(y6)  # sin q5 (cos q6, -sin q6)
        with np.errstate(invalid="ignore", divide="ignore"):
            h = wrists / np.hypot(x6_z1, y6_z1)
        c6, s6 = x6_z1 * h, -y6_z1 * h  # (N, S, W)

        def on_x4(p):  # x4 . p for the projections p(x6), p(y6), p(z6) on one axis
            return c5 * (c6 * p(x6) - s6 * p(y6)) - s5 * p(z6)

        def on_O4(p):  # O4 = O5 - d5 z4, z4 = -sin q6 x6 - cos q6 y6
            return p(O5) + self.d5_m * (s6 * p(x6) + c6 * p(y6))

        valid = np.isfinite(root)[..., None] & (sin5 >= WRIST_SINGULARITY_SIN)
        return (np.arctan2(s1, c1)[..., None], np.arctan2(s5, c5), np.arctan2(s6, c6),
                on_O4(on_x1), on_O4(on_z0) - self.d1_m, np.arctan2(on_x4(on_z0), on_x4(on_x1)),
                valid)

    def _solve(self, X_06, shoulders, wrists, elbows):
        """All five steps for the signs (S,), (W,), (E,): (Q (N, S, W, E, 6) rad in
        [-pi, pi], NaN where not valid; valid (N, S, W, E))."""
        q1, q5, q6, u, v, q234, valid = self._wrist(X_06, shoulders, wrists)
        bend = self.elbow_angle_rad(np.hypot(u, v))[..., None]  # (N, S, W, 1)
        q3, s3, c3 = elbows * bend, elbows * np.sin(bend), np.cos(bend)
        q2 = wrap_angle(np.arctan2(v, u)[..., None]
                   - np.arctan2(self.a3_m * s3, self.a2_m + self.a3_m * c3))
        Q = np.empty(q2.shape + (6,))
        Q[..., 0], Q[..., 1], Q[..., 2] = q1[..., None], q2, q3
        Q[..., 3] = wrap_angle(q234[..., None] - q2 - q3)
        Q[..., 4], Q[..., 5] = q5[..., None], q6[..., None]
        valid = np.broadcast_to(valid[..., None] & np.isfinite(bend), q2.shape)
        Q[~valid] = np.nan
        return Q, valid

    def _signs(self, q) -> tuple[float, float, float]:
        """(shoulder, elbow, wrist) signs of the joints q (6,) (module docstring)."""
        q2, q23, q234 = np.cumsum(q[1:4])
        x1_O5 = self.a2_m * np.cos(q2) + self.a3_m * np.cos(q23) + self.d5_m * np.sin(q234)
        return (1.0 if x1_O5 <= 0 else -1.0, 1.0 if np.sin(q[2]) >= 0 else -1.0,
                1.0 if np.sin(q[4]) >= 0 else -1.0)

