"""Planner cost on the built-in `paper` scenario.

Prints, from one run, the time of each plan (attraction only, visibility, both) and per
planning step, and the ratio of the Fig. 7 plan's time to one video period (target <= 1:
the whole plan within 40 ms, so that it could be re-planned every frame); the best of
--repeat plans, in wall time and in this process's CPU time (less sensitive to other load
on the machine).

    python benchmarks/bench_planner.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time

from ivs_drake.core.planner import plan_path
from ivs_drake.core.reconstruction import reconstruct
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.planning import constraint_params


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="plans per case (best is kept)")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    scenario = load_scenario("paper")
    K = scenario.camera.intrinsics().K
    period_s = scenario.camera.period_s
    start = time.perf_counter()
    recon = reconstruct(scenario.desired_image(), scenario.initial_image(), K,
                        plane_idx=scenario.reference_indices())
    print(f"reconstruction (with refinement): {1e3 * (time.perf_counter() - start):.1f} ms")
    for potentials in ("none", "visibility", "both"):
        task = constraint_params(scenario, potentials, scenario.guarded_pair_indices())
        plans, cpu_s = [], []
        for _ in range(args.repeat):
            start_cpu = time.process_time()
            plans.append(plan_path(recon, K, scenario.planner, task))
            cpu_s.append(time.process_time() - start_cpu)
        best = min(plans, key=lambda plan: plan.time_s)
        print(f"plan {potentials:<10} {best.status:<10} {best.iterations:4d} steps "
              f"{1e3 * best.time_s:7.1f} ms  {1e6 * best.time_s / best.iterations:6.0f} us/step  "
              f"plan / video period = {best.time_s / period_s:5.2f}  "
              f"(CPU {1e3 * min(cpu_s):6.1f} ms)")


if __name__ == "__main__":
    main()
