"""The planner with the arm and its workcell, on a campaign's poses and drawn obstacles.

For N trials of the campaign distribution (ivs_drake.campaign.sampling, seed S, with
--obstacles K drawn as ``ivs-drake campaign --obstacles K`` draws them), the arm's set-up
of a Drake run (inverse kinematics, the true images in ideal mode) and the plan made the
way the run makes it (:func:`ivs_drake.drake.plan_tests.arm_plan_tests`). Prints, from one
run: plans found, the global stage's time per plan (median and worst; targets <= 1 s and
<= 10 s) and its restarts per plan. With --compare, the same poses are also planned with the
tests the arm gave before the workcell check (the elbow reach in the search, the joint-path
check after it), and the restarts of both are printed side by side.

    python benchmarks/bench_workcell_planner.py [--trials N] [--seed S] [--obstacles K]
                                                [--compare]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.base_placement import with_placed_base
from ivs_drake.drake.joint_path_check import joint_path_verdict
from ivs_drake.drake.plan_tests import arm_plan_tests
from ivs_drake.drake.pose_ik import solve_task_poses
from ivs_drake.drake.reach import reach_test
from ivs_drake.drake.task_setup import exact_camera
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.planning import plan_task


def plan_both(scenario, compare: bool):
    """{variant: plan} for one trial's scenario (None when the arm cannot reach a pose)."""
    kin = ArmKinematics(scenario.robot.X_WBase.X())
    X_WT = scenario.X_WT()
    X_WC_i, X_WC_d = X_WT @ scenario.X_TC_initial(), X_WT @ scenario.X_TD()
    initial, desired = solve_task_poses(kin, scenario.robot, X_WC_i, X_WC_d)
    if not (initial.ok and desired.ok):
        return None
    truth = exact_camera(scenario)
    s_star, s_i = truth.view(scenario.X_TD()).uv, truth.view(scenario.X_TC_initial()).uv
    X_WC_i = kin.camera_pose(initial.q)
    prior = kin.displacement(desired.q, initial.q)
    plans = {"workcell": plan_task(scenario, s_star, s_i, robot_tests=arm_plan_tests(
        scenario, kin, initial.q, X_WC_i, prior), X_DC_prior=prior).plan}
    if compare:
        d_est, robot = scenario.d_star_estimate_m, scenario.robot
        plans["elbow only"] = plan_task(
            scenario, s_star, s_i, X_DC_prior=prior,
            accept=lambda Y: joint_path_verdict(kin, robot, d_est, Y, X_WC_i, initial.q),
            reachable=reach_test(kin, robot, d_est, X_WC_i, initial.q)).plan
    return plans


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--obstacles", type=int, default=2)
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--compare", action="store_true")
    args = parser.parse_args()
    base = with_placed_base(load_scenario(args.scenario))
    ranges = PoseRanges(obstacles=args.obstacles)
    figures = {}
    t0 = time.perf_counter()
    for trial in range(args.trials):
        scenario, _ = trial_scenario(base, args.seed, trial, ranges)
        plans = plan_both(scenario, args.compare)
        for variant, plan in (plans or {}).items():
            row = figures.setdefault(variant, {"ok": 0, "n": 0, "times": [], "restarts": [],
                                               "found": []})
            row["n"] += 1
            row["ok"] += bool(plan.ok)
            g = plan.global_stage
            if g is not None:
                row["times"].append(g["time_s"])
                row["restarts"].append(g["restarts"])
                row["found"].append(bool(plan.ok))
            print(f"trial {trial:3d} {variant:10s} {plan.status:12s} stage {plan.stage:15s} "
                  f"{plan.time_s:6.2f} s" + ("" if g is None else
                                              f" (global stage {g['time_s']:.2f} s)"), flush=True)
    print(f"\n{args.scenario}, {args.trials} trials, seed {args.seed}, {args.obstacles} "
          f"obstacles ({time.perf_counter() - t0:.0f} s)")
    for variant, row in figures.items():
        times = np.array(row["times"])
        found = times[np.array(row["found"], dtype=bool)] if len(times) else times
        timing = (f"global stage in {len(times)} plans: median {np.median(times):.2f} s, "
                  f"worst {times.max():.2f} s (targets 1 s, 10 s), worst of the "
                  f"{len(found)} found {found.max() if len(found) else float('nan'):.2f} s; "
                  f"restarts per plan {np.mean(row['restarts']):.2f} (total "
                  f"{sum(row['restarts'])})" if len(times) else "global stage never ran")
        print(f"  {variant}: planned {row['ok']}/{row['n']}; {timing}")


if __name__ == "__main__":
    main()
