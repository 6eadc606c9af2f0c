"""Throughput of a campaign on the built-in `paper` scenario.

Prints, from one run:

- the time of one trial (every controller, this process, no pool);
- where a trial's time goes, over the first --split trials in this process: the trial's
  pose (sampling), the set-up of the Drake run (IK, images, and for the planned law
  plan_task: its global stage rrt_connect and the joint-path check joint_path_verdict),
  the video-rate loop (the Drake simulation), the metrics; seconds per trial and shares of
  the trials' wall time (nested parts are inside their parents);
- the wall time of a campaign of --trials trials on --workers local processes, as trials
  and runs (trial x controller) per minute, and the CPU time its workers used per trial
  (less sensitive to other load on the machine than the wall time); the ratio of the
  campaign's time per trial to the single trial's (below 1: the pool pays off; 1 / workers
  at best), and the pool's efficiency (the trials' own wall times over workers x the
  campaign's wall time).

    python benchmarks/bench_campaign.py [--trials N] [--workers K] [--split M] [--rendered]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import time
from collections import defaultdict

from timing import timed  # benchmarks/timing.py, beside this script

from ivs_drake.campaign import PoseRanges, run_campaign, trials
from ivs_drake.campaign.runner import check_controllers
from ivs_drake.campaign.trials import TrialTask, run_trial
from ivs_drake.drake import plan_tests, prepare
from ivs_drake.drake import run as drake_run
from ivs_drake.report import metrics
from ivs_drake.scenario import load_scenario
from ivs_drake.servo import planning

#: (label, module, attribute): the parts of a trial timed by --split, parents first, each
#: patched in the module that calls it (the first of several attributes the module has:
#: older versions of the package).
PARTS = (("pose (trial_scenario)", trials, ("_trial_scenario", "trial_scenario")),
         ("set-up (prepare_run)", drake_run, "prepare_run"),
         ("  plan_task", prepare, "plan_task"),
         ("    global stage (rrt_connect)", planning, "rrt_connect"),
         ("    joint-path check (verdict)", plan_tests, "joint_path_verdict"),
         ("loop (Drake simulation)", drake_run, "_simulate"),
         ("diagram (make_servo_diagram)", drake_run, "make_servo_diagram"),
         ("metrics (run_metrics)", metrics, "run_metrics"))


@contextlib.contextmanager
def timed_parts(seconds: dict):
    """Wrap every PARTS function so that its calls add their wall time to seconds[label]."""
    names = [next(n for n in ((name,) if isinstance(name, str) else name)
                  if hasattr(module, n)) for _, module, name in PARTS]
    originals = [(module, name, getattr(module, name))
                 for (_, module, _), name in zip(PARTS, names)]

    try:
        for (label, _, _), (module, name, function) in zip(PARTS, originals):
            setattr(module, name, timed(seconds, label, function))
        yield seconds
    finally:
        for module, name, function in originals:
            setattr(module, name, function)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--controllers", nargs="+", default=None)
    parser.add_argument("--split", type=int, default=4, help="trials timed part by part")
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

    if args.split > 0:
        with timed_parts(defaultdict(float)) as seconds:
            start = time.perf_counter()
            for trial in range(args.split):
                for controller in controllers:
                    run_trial(TrialTask(scenario, args.seed, trial, controller, mode, ranges))
            total_s = time.perf_counter() - start
        print(f"where the time goes, trials 0-{args.split - 1} in this process: "
              f"{total_s / args.split:.2f} s per trial")
        for label, _, _ in PARTS:
            print(f"  {label:34s} {seconds[label] / args.split:6.3f} s/trial "
                  f"{100 * seconds[label] / total_s:5.1f} %")

    cpu_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    rows = run_campaign(scenario, trials=args.trials, seed=args.seed, mode=mode,
                        controllers=controllers, ranges=ranges, workers=args.workers)
    campaign_s = time.perf_counter() - start
    cpu_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    workers_cpu_s = (cpu_after.ru_utime - cpu_before.ru_utime
                     + cpu_after.ru_stime - cpu_before.ru_stime)
    busy_s = sum(row["wall_time_s"] for row in rows)
    print(f"campaign: {args.trials} trials x {len(controllers)} controllers on "
          f"{args.workers} workers in {campaign_s:.1f} s: "
          f"{60 * args.trials / campaign_s:.1f} trials/min, {60 * len(rows) / campaign_s:.1f} "
          f"runs/min; workers' CPU {workers_cpu_s / args.trials:.2f} s per trial (start-up "
          "included)")
    print(f"time per trial / one trial's time: {campaign_s / args.trials / single_s:.2f} "
          f"(best 1/workers = {1 / args.workers:.2f}); pool efficiency "
          f"{busy_s / (args.workers * campaign_s):.0%}; errors: "
          f"{sum(bool(row['error']) for row in rows)}")


if __name__ == "__main__":
    main()
