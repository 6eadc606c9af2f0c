"""Cost of the two planning stages on the default campaign's poses.

For N trials of the campaign distribution (ivs_drake.campaign.sampling, seed S), from the
exact images of the true camera: stage one alone (the paper's potential field) and the
global stage alone (RRT-Connect, no arm check), their outcomes and plan times. Prints the
median and worst global-stage time (targets: <= 0.5 s median, <= 5 s worst per plan), and
stage one on the paper case (target <= 40 ms), from one run.

    python benchmarks/bench_global_planner.py [--trials N] [--seed S] [--set FIELD=VALUE ...]

--set overrides a scenario field (YAML value) to compare variants on the same poses, e.g.
``--set planner.global_stage.look_at_fraction=0`` (rotations sampled uniformly).
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np
import yaml

from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.planning import plan_task
from ivs_drake.servo.true_camera import TrueCamera


def _best_of(count, plan):
    return min((plan() for _ in range(count)), key=lambda p: p.time_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a scenario override (repeatable), e.g. planner.eps=0.02")
    args = parser.parse_args()
    if args.trials < 1 or args.seed < 0:
        parser.error("--trials must be >= 1 and --seed >= 0")
    bad = [item for item in args.set if "=" not in item]
    if bad:
        parser.error(f"--set takes FIELD=VALUE, got {bad[0]!r}")
    try:
        overrides = {key: yaml.safe_load(value) for key, value in
                     (item.split("=", 1) for item in args.set)}
        paper = with_overrides(load_scenario("paper"), **overrides)
    except ValueError as error:  # an unknown field or a bad value
        parser.error(str(error))
    fig7 = _best_of(5, lambda: plan_task(paper, paper.desired_image(), paper.initial_image(),
                                         method="potential-field").plan)
    print(f"stage one, paper case (Fig. 7): {fig7.status}, {fig7.iterations} steps, "
          f"{1e3 * fig7.time_s:.1f} ms (target <= 40 ms: ratio {fig7.time_s / 0.040:.2f})")
    one, two, times, iterations = collections.Counter(), collections.Counter(), [], []
    start = time.perf_counter()
    for trial in range(args.trials):
        scenario, _ = trial_scenario(paper, args.seed, trial, PoseRanges())
        camera = TrueCamera(scenario)
        s_star, s_i = camera.view(scenario.X_TD()).uv, camera.view(scenario.X_TC_initial()).uv
        one[plan_task(scenario, s_star, s_i, method="potential-field").plan.status] += 1
        plan = plan_task(scenario, s_star, s_i, method="global").plan
        two[plan.status] += 1
        if plan.global_stage is not None:
            times.append(plan.global_stage["time_s"])
            iterations.append(plan.global_stage["iterations"])
    iterations = np.array(iterations)
    times = np.array(times)
    print(f"{args.trials} trials (seed {args.seed}), {time.perf_counter() - start:.0f} s")
    print(f"stage one alone:    {dict(one)}")
    print(f"global stage alone: {dict(two)}")
    if times.size:
        print(f"global stage time per plan: median {np.median(times):.2f} s "
              f"(target 0.5: ratio {np.median(times) / 0.5:.2f}), 90 % {np.quantile(times, 0.9):.2f} s, "
              f"worst {times.max():.2f} s (target 5: ratio {times.max() / 5.0:.2f}); "
              f"iterations median {np.median(iterations):.0f}, worst {iterations.max()}")


if __name__ == "__main__":
    main()
