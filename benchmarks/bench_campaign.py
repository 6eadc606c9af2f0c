"""Throughput of a campaign on the built-in `paper` scenario (issue: campaigns).

Prints, from one run: the time of one trial (every controller, this process, no pool);
the wall time of a campaign of --trials trials on --workers local processes, as trials
and runs (trial x controller) per minute; the ratio of the campaign's time per trial to
the single trial's (below 1: the pool pays off; 1 / workers at best), and the pool's
efficiency (the trials' own wall times over workers x the campaign's wall time).

    python benchmarks/bench_campaign.py [--trials N] [--workers K] [--rendered]
"""

from __future__ import annotations

import argparse
import os
import time

from ivs_drake.campaign import PoseRanges, run_campaign
from ivs_drake.campaign.runner import TrialTask, check_controllers, run_trial
from ivs_drake.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--controllers", nargs="+", default=None)
    parser.add_argument("--rendered", action="store_true", help="rendered mode (else ideal)")
    args = parser.parse_args()
    mode = "rendered" if args.rendered else "ideal"
    scenario, ranges = load_scenario("paper"), PoseRanges()
    controllers = check_controllers(args.controllers)

    start = time.perf_counter()
    single = [run_trial(TrialTask(scenario, args.seed, 0, c, mode, ranges)) for c in controllers]
    single_s = time.perf_counter() - start
    each = ", ".join(f"{r['controller']} {r['status']} {r['wall_time_s']:.2f} s" for r in single)
    print(f"one trial ({len(controllers)} controllers, {mode}, this process): "
          f"{single_s:.2f} s ({each})")

    start = time.perf_counter()
    rows = run_campaign(scenario, trials=args.trials, seed=args.seed, mode=mode,
                        controllers=controllers, ranges=ranges, workers=args.workers)
    campaign_s = time.perf_counter() - start
    busy_s = sum(row["wall_time_s"] for row in rows)
    print(f"campaign: {args.trials} trials x {len(controllers)} controllers on "
          f"{args.workers} workers in {campaign_s:.1f} s: "
          f"{60 * args.trials / campaign_s:.1f} trials/min, {60 * len(rows) / campaign_s:.1f} "
          "runs/min")
    print(f"time per trial / one trial's time: {campaign_s / args.trials / single_s:.2f} "
          f"(best 1/workers = {1 / args.workers:.2f}); pool efficiency "
          f"{busy_s / (args.workers * campaign_s):.0%}; errors: "
          f"{sum(bool(row['error']) for row in rows)}")


if __name__ == "__main__":
    main()
