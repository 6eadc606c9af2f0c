"""Speed of the no-Drake ideal closed loop on the built-in `paper` scenario.

Runs :func:`ivs_drake.servo.ideal_loop.run_ideal` (planned law, Fig. 7 settings) and prints the
planning time apart from the video-rate loop's, the loop's real-time factor (simulated
seconds over the loop's wall seconds, target >= 300x: 16 s simulated in <= 53 ms) and
the loop's cost per frame, split into the true camera's view, the control law, the
reference s*(t), the supervisor, the log, the tracking law's models (prepared once, when
the loop starts; its cost spread over the frames) and the rest (the camera's motion, the
loop itself). The real-time factor is the best of --repeat plain runs; the split comes from one
more run with every part timed (the timers add a little, shown as that run's total).

    python benchmarks/bench_ideal_loop.py [--repeat N]
"""

from __future__ import annotations

import argparse
from collections import defaultdict

from timing import timed  # benchmarks/timing.py, beside this script

from ivs_drake.core.servo_law import ServoLaw
from ivs_drake.core.timing import SampledReference
from ivs_drake.scenario import load_scenario
from ivs_drake.servo import ideal_loop
from ivs_drake.servo.records import RunLog, RunRecorder
from ivs_drake.servo.supervisor import Supervisor
from ivs_drake.servo.true_camera import TrueCamera

TARGET_REAL_TIME_FACTOR = 300.0

# (label, owner, attribute): the parts of a frame that the instrumented run times.
PARTS = (
    ("true camera view", TrueCamera, "view"),
    ("control law", ServoLaw, "twist"),
    ("reference s*(t)", SampledReference, "reference"),
    ("supervisor", Supervisor, "check"),
    ("log", RunLog, "add_frame"),
    ("law's models (once)", ServoLaw, "prepare"),
)


def _instrumented_run(scenario) -> tuple[object, dict]:
    """One run with the PARTS timed from the start of the loop on: (result, seconds per
    label)."""
    seconds: dict[str, float] = defaultdict(float)
    originals = [(owner, name, getattr(owner, name)) for _, owner, name in PARTS]
    original_loop_starts = RunRecorder.loop_starts

    def loop_starts(recorder):
        seconds.clear()  # the views of the first images and the planning do not count
        original_loop_starts(recorder)

    try:
        for (label, owner, name), (_, _, function) in zip(PARTS, originals):
            setattr(owner, name, timed(seconds, label, function))
        RunRecorder.loop_starts = loop_starts
        result = ideal_loop.run_ideal(scenario)
    finally:
        for owner, name, function in originals:
            setattr(owner, name, function)
        RunRecorder.loop_starts = original_loop_starts
    return result, dict(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5,
                        help="plain runs; the fastest loop gives the real-time factor")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    scenario = load_scenario("paper")
    runs = [ideal_loop.run_ideal(scenario) for _ in range(args.repeat)]
    best = min(runs, key=lambda run: run.loop_time_s)
    frames = len(best.log["t_s"])
    simulated_s = float(best.log["t_s"][-1])
    plan_s = best.task.plan.time_s if best.task is not None else 0.0
    factor = simulated_s / best.loop_time_s
    print(f"status {best.status}: {frames} frames, {simulated_s:.2f} s simulated "
          f"(video period {1e3 * scenario.camera.period_s:.0f} ms)")
    print(f"set-up and planning {best.wall_time_s - best.loop_time_s:.3f} s "
          f"(of which the plan {plan_s:.3f} s)")
    print(f"loop {1e3 * best.loop_time_s:.1f} ms (best of {args.repeat}), "
          f"{1e3 * best.loop_time_s / frames:.3f} ms per frame")
    print(f"loop real-time factor {factor:.0f}x, target {TARGET_REAL_TIME_FACTOR:.0f}x: "
          f"factor / target = {factor / TARGET_REAL_TIME_FACTOR:.2f}")

    timed, seconds = _instrumented_run(scenario)
    frames = len(timed.log["t_s"])
    seconds["rest (motion, loop)"] = timed.loop_time_s - sum(seconds.values())
    print(f"per frame, one instrumented run (loop {1e3 * timed.loop_time_s:.1f} ms):")
    for label, part_s in seconds.items():
        print(f"  {label:<22} {1e3 * part_s / frames:6.3f} ms  "
              f"{100 * part_s / timed.loop_time_s:5.1f} %")


if __name__ == "__main__":
    main()
