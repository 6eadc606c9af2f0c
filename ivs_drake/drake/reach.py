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

The bend is the elbow joint's |q3| of the arm's closed-form inverse kinematics
(:class:`.analytic_ik.AnalyticIK`, :mod:`ivs_drake.core.ur_ik`) on the shoulder and wrist
branches of the arm's joints at the start (a path that switches branch is refused by the
joint-path check anyway): from the distance |O3 - O1| the camera pose needs from the
shoulder O1 to the wrist-1 centre O3, |O3 - O1|^2 = a2^2 + a3^2 + 2 a2 a3 cos(q3). A pose the
arm cannot reach at all (the wrist-3 centre within d4 of the pan axis, |O3 - O1| > |a2| +
|a3|, or the wrist singular) has no bend (NaN).
"""

from __future__ import annotations

import numpy as np

from ..core.ur_ik import BRANCH_SIGNS
from .analytic_ik import AnalyticIK
from .arm import ArmKinematics
from .joint_path_check import d_star_scales, planned_world_poses


class ElbowReach:
    """The elbow bend of the arm at camera poses (module docstring), on the shoulder and
    wrist branches of the joints ``q`` (6,) (rad).

    Attributes: ik (the arm's :class:`.analytic_ik.AnalyticIK`); a2, a3, d4, d5 the lengths
    |a2|, |a3|, |d4|, |d5| of its DH parameters (m). Raises ValueError when the arm is not
    UR-type (:class:`.analytic_ik.AnalyticIK`).
    """

    def __init__(self, kin: ArmKinematics, q):
        self.ik = AnalyticIK(kin)
        shoulder, _, wrist = BRANCH_SIGNS[self.ik.branch_of(q)]
        self._branch = (int(shoulder < 0), int(wrist < 0))  # wrist_distance_m's indices
        self.a2, self.a3, self.d4, self.d5 = (abs(x) for x in (
            self.ik.a2_m, self.ik.a3_m, self.ik.d4_m, self.ik.d5_m))

    def bend_rad(self, X_WC) -> np.ndarray:
        """(N,) the elbow's bend (rad, 0 straight) at the camera poses X_WC (N, 4, 4), NaN
        where the arm cannot reach."""
        return self.ik.elbow_angle_rad(self.ik.wrist_distance_m(X_WC)[:, self._branch[0],
                                                                      self._branch[1]])

    def wrist_distance_m(self, X_WC) -> np.ndarray:
        """(N, 4) |O3 - O1| (m): the distance from the shoulder to wrist 1 the camera poses
        X_WC (N, 4, 4) need on each of the four shoulder and wrist branches (shoulder +1,
        -1 by wrist +1, -1), NaN where the wrist-3 centre is within d4 of the pan axis or
        the wrist is singular. The pose is within the reach of the upper arm and forearm on
        a branch where this lies in [|a2 - a3|, a2 + a3]."""
        return self.ik.wrist_distance_m(X_WC).reshape(-1, 4)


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

