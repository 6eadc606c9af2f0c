"""Inverse kinematics of a task's two camera poses, with no seed tied to one pose, and why a
pose the arm cannot reach is out of its reach.

:func:`solve_task_poses` solves the initial camera pose, then the desired one from the
initial solution (the joint path between them starts on the initial pose's branch):

1. With ``robot.q_seed_rad`` given, from that seed (:func:`~.numeric_ik.solve_ik`): when
   both poses are reached so, that is the answer (the same numbers as a single seeded
   solve).
2. Otherwise (no seed, or the seed fails at either pose), from every seed of
   :func:`branch_seeds`: the 16 usual UR postures at the pose's azimuth about the base
   (:func:`.placement.seed_configurations`: shoulder toward or away from the pose, lift
   -2.2 or -0.9 rad, elbow +-1.5 rad, wrist 2 +-pi/2), solved in lockstep; a seed whose
   solve stops at a joint limit is solved again without limits and its solution wrapped
   by whole turns into the limits when it fits. The initial solutions are ranked by
   (both poses' joints at least robot.joint_limit_margin_rad from their limits, the elbow
   up at both poses (:func:`.placement.elbow_height` in W), the smallest distance of a
   joint to its limit over both poses), the first seed winning a tie; the first in that
   order whose desired pose is reached from it is kept. Deterministic.

A pose not reached gets a reason (:func:`unreachable_reason`), first that applies of:
the distance (the wrist-1 centre the pose needs, on every shoulder and wrist branch, lies
beyond a2 + a3 of the shoulder: :meth:`.reach.ElbowReach.wrist_distance_m`; or within
|a2 - a3|; or the wrist on the pan axis), a joint limit (reached only with a joint beyond
a limit, or within the margin of one: which joint, at which value, which limit), the
residual of the closest solution (position in mm, orientation in deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from .arm import UR5E_JOINTS, ArmKinematics
from .joint_path_check import ik_options
from .numeric_ik import PoseError, _ik_options, _solve_ik
from .placement import SKELETON, elbow_height, seed_configurations
from .reach import ElbowReach


@dataclass(frozen=True)
class PoseSolution:
    """One camera pose's inverse kinematics: q (6,) rad, or None when not reached;
    error: the residual of q (of the closest solve when not reached); reason: why it is
    not reached ("" when it is); seed: where q came from ("q_seed_rad", "the initial
    pose's solution", "branch seed k" of :func:`branch_seeds`)."""

    q: np.ndarray | None
    error: PoseError
    reason: str = ""
    seed: str = ""

    @property
    def ok(self) -> bool:
        return self.q is not None


def branch_seeds(kin: ArmKinematics, X_WC) -> np.ndarray:
    """(16, 6) the IK seeds of :func:`.placement.seed_configurations` at the azimuth of the
    camera's origin about the base's z axis (X_WC (4, 4) in W)."""
    p_BC = kin.X_WBase.inverse().multiply(np.asarray(X_WC, dtype=float)[:3, 3])
    return seed_configurations(float(np.arctan2(p_BC[1], p_BC[0])))


def _solve(kin, X_WC, Q, lo, hi, robot):
    """(Q (K, 6), ok [K], errors [K]): the pose X_WC (4, 4) solved from the seeds Q (K, 6)
    in lockstep, the joints kept within [lo, hi]."""
    targets = [RigidTransform(np.asarray(X_WC, dtype=float))] * len(Q)
    return _solve_ik(kin.plant, kin.context, kin.frame_C, targets, np.array(Q, dtype=float),
                     lo, hi, **_ik_options(**ik_options(robot)))


def _wrapped(q, lo, hi) -> np.ndarray:
    """q (6,) with each joint moved by whole turns to the value nearest the middle of its
    limits (the same arm configuration)."""
    mid = np.where(np.isfinite(lo + hi), (lo + hi) / 2, 0.0)
    return q - 2 * np.pi * np.round((q - mid) / (2 * np.pi))


def pose_candidates(kin: ArmKinematics, X_WC, robot, lo, hi):
    """The solutions of the pose X_WC (4, 4) from :func:`branch_seeds`: (found, free, best):
    found a list of (seed index, q (6,), PoseError) within [lo, hi]; free the same for
    solutions only beyond a limit (without limits); best the PoseError of the closest
    solve (within the limits)."""
    seeds = branch_seeds(kin, X_WC)
    Q, ok, errors = _solve(kin, X_WC, seeds, lo, hi, robot)
    found = [(k, Q[k].copy(), errors[k]) for k in range(len(seeds)) if ok[k]]
    free = []
    retry = [k for k in range(len(seeds)) if not ok[k]]
    if retry:
        inf = np.full(len(lo), np.inf)
        Q_free, ok_free, errors_free = _solve(kin, X_WC, seeds[retry], -inf, inf, robot)
        for i, k in enumerate(retry):
            if ok_free[i]:
                q = _wrapped(Q_free[i], lo, hi)
                inside = np.all((q >= lo) & (q <= hi))
                (found if inside else free).append((k, q, errors_free[i]))
    found.sort(key=lambda row: row[0])
    best = min(errors, key=lambda e: (e.position_m, e.rotation_rad))
    return found, free, best


def _limit_distance(q, lo, hi) -> float:
    """The smallest distance (rad) of a joint of q (6,) to its limit."""
    return float(np.minimum(q - lo, hi - q).min())


def solve_task_poses(kin: ArmKinematics, robot, X_WC_initial, X_WC_desired
                     ) -> tuple[PoseSolution, PoseSolution]:
    """(initial, desired) PoseSolution of the camera poses X_WC_initial, X_WC_desired
    (4, 4, in W) for the arm ``kin`` and the scenario's RobotConfig ``robot`` (module
    docstring)."""
    options = ik_options(robot)
    seeded = None
    if robot.q_seed_rad is not None:
        q, ok, error = kin.ik(X_WC_initial, robot.q_seed_rad, **options)
        if ok:
            seeded = PoseSolution(q, error, seed="q_seed_rad")
            q_d, ok_d, error_d = kin.ik(X_WC_desired, q, **options)
            if ok_d:
                return seeded, PoseSolution(q_d, error_d, seed="the initial pose's solution")
    lo, hi = kin.limits
    found, free, best = pose_candidates(kin, X_WC_initial, robot, lo, hi)
    starts = ([] if seeded is None else [("q_seed_rad", seeded.q, seeded.error)]) + [
        (f"branch seed {k}", q, error) for k, q, error in found]
    if not starts:
        return (PoseSolution(None, best, unreachable_reason(kin, X_WC_initial, robot, free,
                                                            best, lo, hi)),
                _not_tried(best))
    Q_d, ok_d, errors_d = _solve(kin, X_WC_desired, [q for _, q, _ in starts], lo, hi, robot)
    ranked = []
    for i, (seed, q, error) in enumerate(starts):
        if not ok_d[i]:
            continue
        margin = min(_limit_distance(q, lo, hi), _limit_distance(Q_d[i], lo, hi))
        elbow = min(elbow_height(kin.body_origins(q_j, SKELETON)) for q_j in (q, Q_d[i]))
        key = (margin >= robot.joint_limit_margin_rad, elbow > 0, margin)
        ranked.append((key, -i, seed, q, error, Q_d[i], errors_d[i]))
    if ranked:
        _, _, seed, q, error, q_d, error_d = max(ranked, key=lambda row: row[:2])
        if min(_limit_distance(q, lo, hi), _limit_distance(q_d, lo, hi)) >= \
                robot.joint_limit_margin_rad:
            return (PoseSolution(q, error, seed=seed),
                    PoseSolution(q_d, error_d, seed="the initial pose's solution"))
        which, q_bad = ("initial", q) if _limit_distance(q, lo, hi) < \
            robot.joint_limit_margin_rad else ("desired", q_d)
        why = f"at the {which} pose {_margin_reason(q_bad, lo, hi, robot)}"
        return (PoseSolution(None, error, why), _not_tried(error_d))
    initial = starts[0]
    return (PoseSolution(initial[1], initial[2], seed=initial[0]),
            PoseSolution(None, errors_d[0], _desired_reason(kin, X_WC_desired, robot, lo, hi,
                                                            len(starts))))


def solve_pose(kin: ArmKinematics, robot, X_WC) -> PoseSolution:
    """The PoseSolution of the one camera pose X_WC (4, 4, in W), solved as the initial
    pose of :func:`solve_task_poses` (its desired pose the same)."""
    return solve_task_poses(kin, robot, X_WC, X_WC)[0]


def _not_tried(error: PoseError) -> PoseSolution:
    """The desired pose's PoseSolution when the initial one has none to start from."""
    return PoseSolution(None, error, "not solved (the initial pose is not reached)")


def _desired_reason(kin, X_WC_desired, robot, lo, hi, n_starts: int) -> str:
    """Why the desired pose is reached from none of the n_starts initial solutions."""
    found, free, best = pose_candidates(kin, X_WC_desired, robot, lo, hi)
    if found:
        return (f"reached from none of the initial pose's {n_starts} solutions: only on "
                "another branch (the path would switch branch)")
    return unreachable_reason(kin, X_WC_desired, robot, free, best, lo, hi)


def unreachable_reason(kin: ArmKinematics, X_WC, robot, free, best: PoseError, lo, hi
                       ) -> str:
    """Why the pose X_WC (4, 4) is not reached (module docstring): free, best as
    :func:`pose_candidates` gives them."""
    distance = reach_shortfall(kin, X_WC)
    if distance:
        return distance
    if free:
        return min((_beyond_limit(q, lo, hi) for _, q, _ in free), key=lambda r: r[0])[1]
    n = len(branch_seeds(kin, X_WC))
    closest = (f"misses it by {1e3 * best.position_m:.2f} mm and "
               f"{math.degrees(best.rotation_rad):.2f} deg")
    if best.position_m <= robot.ik_tol_m:
        closest = (f"reaches its position but not its orientation (off by "
                   f"{math.degrees(best.rotation_rad):.2f} deg)")
    return f"no solution from {n} seeds: the closest ({best}) {closest}"


def reach_shortfall(kin: ArmKinematics, X_WC) -> str:
    """"" when the camera pose X_WC (4, 4) is within the reach of the upper arm and the
    forearm on some branch; otherwise by how much it is not (mm)."""
    reach = ElbowReach(kin, seed_configurations(0.0)[0])
    rho = reach.wrist_distance_m(np.asarray(X_WC, dtype=float)[None])[0]
    a2, a3 = reach.a2, reach.a3
    if np.isnan(rho).all():
        return (f"the wrist would lie within d4 = {1e3 * reach.d4:.1f} mm of the shoulder's "
                "pan axis")
    rho = rho[np.isfinite(rho)]
    if rho.min() > a2 + a3 + 1e-9:
        return (f"it lies {1e3 * (rho.min() - a2 - a3):.1f} mm beyond the arm's reach from "
                f"the shoulder (wrist 1 needed {1e3 * rho.min():.1f} mm from the shoulder; the "
                f"upper arm and forearm reach a2 + a3 = {1e3 * (a2 + a3):.1f} mm)")
    if rho.max() < abs(a2 - a3) - 1e-9:
        return (f"it lies {1e3 * (abs(a2 - a3) - rho.max()):.1f} mm too close to the shoulder "
                f"(wrist 1 needed {1e3 * rho.max():.1f} mm from it; the folded arm reaches "
                f"|a2 - a3| = {1e3 * abs(a2 - a3):.1f} mm)")
    return ""


def _beyond_limit(q, lo, hi) -> tuple[float, str]:
    """(total excess (rad), the reason) of a solution q (6,) beyond its joint limits."""
    excess = np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)
    i = int(excess.argmax())
    limit = lo[i] if q[i] < lo[i] else hi[i]
    return float(excess.sum()), (f"reached only with {UR5E_JOINTS[i]} at {q[i]:.4g} rad, "
                                 f"{excess[i]:.3g} rad beyond its limit {limit:.4g} rad")


def _margin_reason(q, lo, hi, robot) -> str:
    """The joint of q (6,) nearest its limit, when within robot.joint_limit_margin_rad."""
    margin = np.minimum(q - lo, hi - q)
    i = int(margin.argmin())
    limit = lo[i] if q[i] - lo[i] < hi[i] - q[i] else hi[i]
    return (f"every solution has a joint within the margin of its limit: {UR5E_JOINTS[i]} at "
            f"{q[i]:.4g} rad, {margin[i]:.3g} rad from its limit {limit:.4g} rad (margin "
            f"{robot.joint_limit_margin_rad:g} rad)")
