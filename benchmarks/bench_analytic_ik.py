"""Time the arm's closed-form inverse kinematics (ivs_drake.drake.analytic_ik: the eight
solutions of 10 000 camera poses in one call, and the solution on one branch) against the
numeric solve_ik (damped least squares, the paper scenario's IK tolerances) over 200 of
those poses, each seeded 0.05 rad a joint from the joints it was made from; wall time per
pose (the closed form: the median of 5 calls).

Run from the repository: PYTHONPATH=. python benchmarks/bench_analytic_ik.py
"""
import time

import numpy as np
from pydrake.math import RigidTransform

from ivs_drake.drake.analytic_ik import AnalyticIK
from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.joint_path_check import ik_options
from ivs_drake.scenario import load_scenario

N_ANALYTIC, N_NUMERIC, SEED_OFFSET_RAD = 10_000, 200, 0.05
robot = load_scenario("paper").robot
kin = ArmKinematics(RigidTransform(robot.X_WBase.X()))
ik = AnalyticIK(kin)
rng = np.random.default_rng(0)
q = rng.uniform(ik.q_min, ik.q_max, size=(N_ANALYTIC, 6))
X_WC = np.array([kin.camera_pose(qi) for qi in q])


def per_pose_s(call, n, repeats=5) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return float(np.median(times)) / n


analytic = per_pose_s(lambda: ik.solve(X_WC), N_ANALYTIC)
branch = per_pose_s(lambda: ik.solve_branch(X_WC, q[0], limit_margin_rad=0.1), N_ANALYTIC)
Q, valid = ik.solve(X_WC)
found = np.nanmin(np.abs((Q - q[:, None] + np.pi) % (2 * np.pi) - np.pi).max(axis=2), axis=1)

seeds = q[:N_NUMERIC] + rng.uniform(-SEED_OFFSET_RAD, SEED_OFFSET_RAD, size=(N_NUMERIC, 6))
start, reached = time.perf_counter(), 0
for X, seed in zip(X_WC[:N_NUMERIC], seeds):
    reached += bool(kin.ik(X, seed, **ik_options(robot))[1])
numeric = (time.perf_counter() - start) / N_NUMERIC

print(f"analytic IK, 8 solutions: {1e6 * analytic:.2f} us/pose over {N_ANALYTIC} poses "
      f"(the joints the poses were made from among them to {found.max():.1g} rad; "
      f"{valid.sum(axis=1).mean():.2f} valid solutions a pose)")
print(f"analytic IK, one branch:  {1e6 * branch:.2f} us/pose over {N_ANALYTIC} poses")
print(f"numeric solve_ik:         {1e6 * numeric:.0f} us/pose over {N_NUMERIC} poses "
      f"({reached} reached, tol {robot.ik_tol_m:g} m / {robot.ik_tol_rad:g} rad, seeds "
      f"{SEED_OFFSET_RAD} rad a joint off)")
print(f"ratio numeric / analytic: {numeric / analytic:.0f} (8 solutions), "
      f"{numeric / branch:.0f} (one branch)")
