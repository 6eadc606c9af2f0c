"""The arm's elbow reach: which planned configurations the arm can reach at the d* estimate.

Phase b of the method (docs/method.md sec. 9, joint space; sec. 10.3) judges a planned
path by inverse kinematics at several d* scales, after the search. Near the edge of the
arm's reach (the elbow straight: its singularity) the inverse kinematics stalls and, in a
run, the arm lags the plan until a mark leaves the image; with a long true focal length the
global stage's paths retreat farther and meet that edge at the estimate in every restart.
So the global stage's search is given this test (:func:`reach_test`, the ``reachable``
option of :func:`ivs_drake.servo.planning.plan_task`) and keeps to configurations whose camera
pose, placed at the d* estimate, leaves the elbow bent by at least
``robot.min_elbow_bend_rad`` (at the nearest d* of the joint-path check's range that places
the taught goal in reach when the estimate does not: :func:`reach_test`).

The arm is UR-type (models/ur5e.urdf): a vertical shoulder-pan axis z0; the shoulder-lift,
elbow and wrist-1 axes parallel (n), the links a2 (shoulder to elbow) and a3 (elbow to
wrist-1) in the plane normal to n through the shoulder point p1; the wrist-2 centre p4 =
p3 + d4 n (p3 the wrist-1 centre); the wrist-3 centre p5 = p4 + d5 z4 (z4 the wrist-2 axis,
normal to n and to the wrist-3 axis z6). From a camera pose, p5 and z6 follow (fixed in the
camera frame C). Then n is the horizontal unit vector with n . (p5 - p1) = d4 (two shoulder
branches), z4 = +-(n x z6) / |n x z6| (two wrist branches), p3 = p5 - d5 z4 - d4 n, and the
elbow's bend beta (0: straight) from |p3 - p1|^2 = a2^2 + a3^2 + 2 a2 a3 cos(beta). The
branches are those of the arm's joints at the start (a path that switches branch is refused
by the joint-path check anyway). A pose the arm cannot reach at all (p5 within d4 of the
pan axis, or |p3 - p1| > a2 + a3) has no bend (NaN).
"""

from __future__ import annotations

import copy
import itertools

import numpy as np

from ..core.pose import invert_pose
from .arm import ArmKinematics
from .joint_path_check import d_star_scales, planned_world_poses

#: The bodies whose frames give the geometry (URDF joint i's child link: its origin on, and
#: its z along, joint i's axis): shoulder, upper arm, forearm, wrist 1, 2 and 3.
LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
         "wrist_3_link")


class ElbowReach:
    """The elbow bend of the arm at camera poses (module docstring), its branches those of
    the joints ``q`` (6,) (rad).

    Raises ValueError when the arm is not UR-type (the shoulder-lift, elbow and wrist-1 axes
    not parallel, or the geometry not reproducing the elbow at q).
    """

    def __init__(self, kin: ArmKinematics, q):
        frames = {name: _body_pose(kin, name, q) for name in LINKS}
        X_WC = kin.camera_pose(q)
        self.z0 = frames["shoulder_link"][:3, 2]
        self.p1 = frames["upper_arm_link"][:3, 3]
        n = frames["upper_arm_link"][:3, 2]
        for name in ("forearm_link", "wrist_1_link"):
            if abs(frames[name][:3, 2] @ n) < 1 - 1e-9:
                raise ValueError(f"ElbowReach: {name}'s axis is not parallel to the shoulder "
                                 f"lift's (not a UR-type arm)")
        origin = {name: frames[name][:3, 3] for name in LINKS}
        self.a2 = float(np.linalg.norm(origin["forearm_link"] - self.p1))
        self.a3 = float(np.linalg.norm(origin["wrist_1_link"] - origin["forearm_link"]))
        self.d4 = float(np.linalg.norm(origin["wrist_2_link"] - origin["wrist_1_link"]))
        self.d5 = float(np.linalg.norm(origin["wrist_3_link"] - origin["wrist_2_link"]))
        X_CW3 = invert_pose(X_WC) @ frames["wrist_3_link"]
        self.p5_C, self.z6_C = X_CW3[:3, 3], X_CW3[:3, 2]  # fixed in C
        h, root = self._horizontal(origin["wrist_3_link"][None])
        self.shoulder = 1.0 if np.cross(self.z0, h[0]) @ n >= 0 else -1.0
        n_found = self._axis_n(h, root)[0]
        z4 = np.cross(n_found, frames["wrist_3_link"][:3, 2])
        self.wrist = 1.0 if z4 @ frames["wrist_2_link"][:3, 2] >= 0 else -1.0
        rho = np.linalg.norm(origin["wrist_1_link"] - self.p1)
        if abs(self._rho(X_WC[None])[0] - rho) > 1e-6:
            raise ValueError("ElbowReach: the arm's geometry does not reproduce its elbow at q "
                             "(not a UR-type arm)")

    def bend_rad(self, X_WC) -> np.ndarray:
        """(N,) the elbow's bend (rad, 0 straight) at the camera poses X_WC (N, 4, 4), NaN
        where the arm cannot reach."""
        cos = (self._rho(X_WC) ** 2 - self.a2**2 - self.a3**2) / (2 * self.a2 * self.a3)
        return np.arccos(np.where(cos <= 1.0 + 1e-12, np.minimum(cos, 1.0), np.nan))

    def wrist_distance_m(self, X_WC) -> np.ndarray:
        """(N, 4) |p3 - p1| (m): the distance from the shoulder to wrist 1 the camera poses
        X_WC (N, 4, 4) need on each of the four shoulder and wrist branches (shoulder +1,
        -1 by wrist +1, -1), NaN where p5 is within d4 of the pan axis. The pose is within
        the reach of the upper arm and forearm on a branch where this lies in
        [|a2 - a3|, a2 + a3]."""
        rows = []
        for shoulder, wrist in itertools.product((1.0, -1.0), repeat=2):
            branch = copy.copy(self)
            branch.shoulder, branch.wrist = shoulder, wrist
            rows.append(branch._rho(X_WC))
        return np.stack(rows, axis=1)

    def _horizontal(self, p5) -> tuple[np.ndarray, np.ndarray]:
        """(h (N, 3) the part of p5 - p1 normal to z0, sqrt(|h|^2 - d4^2) (N,), NaN where
        p5 is within d4 of the pan axis)."""
        d = p5 - self.p1
        h = d - (d @ self.z0)[:, None] * self.z0
        square = np.sum(h * h, axis=1) - self.d4**2
        return h, np.sqrt(np.where(square > 0, square, np.nan))

    def _axis_n(self, h, root) -> np.ndarray:
        """(N, 3) the parallel axes' direction n on the shoulder branch."""
        hh = np.sum(h * h, axis=1)[:, None]
        return (self.d4 * h + self.shoulder * root[:, None] * np.cross(self.z0, h)) / hh

    def _rho(self, X_WC) -> np.ndarray:
        """(N,) |p3 - p1|, the shoulder to wrist-1 distance, at camera poses X_WC (N, 4, 4)."""
        X_WC = np.asarray(X_WC, dtype=float)
        R, p = X_WC[:, :3, :3], X_WC[:, :3, 3]
        p5, z6 = R @ self.p5_C + p, R @ self.z6_C
        h, root = self._horizontal(p5)
        n = self._axis_n(h, root)
        z4 = np.cross(n, z6)
        norm = np.linalg.norm(z4, axis=1, keepdims=True)
        z4 = self.wrist * z4 / np.where(norm > 1e-9, norm, np.nan)
        return np.linalg.norm(p5 - self.d5 * z4 - self.d4 * n - self.p1, axis=1)


def reach_test(kin: ArmKinematics, robot, d_star_est_m: float, X_WC_initial, q_initial):
    """The global stage's reach test (``reachable`` of :func:`ivs_drake.servo.planning.plan_task`;
    the arguments of :func:`.joint_path_check.joint_path_verdict`): callable(Y (N, 6),
    Y_start (6,)) -> (N,) bool, each configuration's camera pose placed with a distance d*
    as in phase b (X_WD = X_WC_initial X_DC(Y_start)^-1, X_DC(Y) = [R(theta u), d* t])
    leaving the elbow bent by at least robot.min_elbow_bend_rad, or by what the start or
    the goal does when less (they are where the arm is and must go: relaxed as the image
    constraints are, docs/method.md sec. 10.1). q_initial (6,): the arm's joints at
    X_WC_initial (4, 4), whose branches it keeps.

    The distance is the estimate d_star_est_m unless it places the start or the goal out
    of the arm's reach: the goal is the pose the arm was taught at, so such an estimate is
    known to be off, and the test uses the d* of the joint-path check's scales
    (:func:`.joint_path_check.d_star_scales` over robot.d_star_uncertainty) nearest to the
    estimate (in ratio; the smaller of two as near) that places both in reach. When none
    does, the test cannot tell and accepts every configuration (the joint-path check's
    scales judge the path, as without it)."""
    min_elbow_bend_rad = robot.min_elbow_bend_rad
    if not 0.0 <= min_elbow_bend_rad <= np.pi / 2:
        raise ValueError(f"min_elbow_bend_rad must be in [0, pi/2], got {min_elbow_bend_rad}")
    reach = ElbowReach(kin, q_initial)
    X_WC_initial = np.asarray(X_WC_initial, dtype=float)
    factors = sorted(d_star_scales(*robot.d_star_uncertainty),
                     key=lambda f: (abs(np.log(f)), f))
    placements = {}  # Y_start's bytes -> (d* (m) or None, the start's and goal's bends)

    def placement(Y_start):
        key = np.asarray(Y_start, dtype=float).tobytes()
        if key not in placements:
            ends = np.vstack([Y_start, np.zeros(6)])
            placements[key] = (None, None)
            for f in factors:
                bend = reach.bend_rad(planned_world_poses(ends, X_WC_initial, f * d_star_est_m))
                if np.isfinite(bend).all():
                    placements[key] = (f * d_star_est_m, bend)
                    break
        return placements[key]

    def reachable(Y, Y_start) -> np.ndarray:
        Y = np.atleast_2d(Y)
        d_star_m, ends = placement(Y_start)
        if d_star_m is None:  # no d* of the range places both the start and the goal in reach
            return np.ones(len(Y), dtype=bool)
        bend = reach.bend_rad(planned_world_poses(np.vstack([Y_start, Y]), X_WC_initial,
                                                  d_star_m))[1:]
        needed = min(min_elbow_bend_rad, *ends)
        return np.isfinite(bend) & (bend >= needed)

    return reachable


def _body_pose(kin: ArmKinematics, name: str, q) -> np.ndarray:
    """X_WB (4, 4) of the arm's body ``name`` at the joints q."""
    kin.plant.SetPositions(kin.context, q)
    return kin.plant.EvalBodyPoseInWorld(
        kin.context, kin.plant.GetBodyByName(name, kin.arm)).GetAsMatrix4()

