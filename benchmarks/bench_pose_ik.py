"""Time the task poses' inverse kinematics (seeded, seedless) and the automatic base
placement on the paper scenario (medians of wall and CPU time).

Run from the repository: PYTHONPATH=. python benchmarks/bench_pose_ik.py
"""
import time
from dataclasses import replace

import numpy as np
from pydrake.math import RigidTransform

from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.base_placement import place_scenario_base
from ivs_drake.drake.pose_ik import solve_task_poses
from ivs_drake.scenario import load_scenario

s = load_scenario("paper"); r = s.robot
kin = ArmKinematics(RigidTransform(r.X_WBase.X())); X_WT = r.X_WT.X()
Xi, Xd = X_WT @ s.X_TC_initial(), X_WT @ s.X_TD()
for label, rr in (("seeded", r), ("no seed", replace(r, q_seed_rad=None))):
    w, c = [], []
    for _ in range(5):
        t, p = time.perf_counter(), time.process_time(); solve_task_poses(kin, rr, Xi, Xd)
        w.append(time.perf_counter() - t); c.append(time.process_time() - p)
    print(f"IK {label}: median wall {np.median(w)*1e3:.1f} ms, cpu {np.median(c)*1e3:.1f} ms")
w, c = [], []
for k in range(3):
    s0 = replace(s, robot=replace(r, X_WBase=None, q_seed_rad=None), noise_seed=k)  # new cache key
    t, p = time.perf_counter(), time.process_time(); pl = place_scenario_base(s0)
    w.append(time.perf_counter() - t); c.append(time.process_time() - p)
print(f"placement (paper, 24 cells, 12 poses): median wall {np.median(w):.2f} s, cpu {np.median(c):.2f} s; {pl.where()}")
