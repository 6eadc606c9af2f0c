"""Stage one alone (the paper's potential field) off the paper's target.

Over seeded initial poses drawn by the campaign's sampler (ivs_drake.campaign.sampling)
around a scenario's initial pose, plans with ``method="potential-field"`` for the
potentials none, visibility and both, from ideal images (scenario.project_marks; no Drake),
and counts, per potentials, the plan statuses, the plans whose field reached the goal, and
of those the ones showing the paper's behaviour (Fig. 5-7), judged by the ground truth on
the planned poses placed with the true d* (ivs_drake.servo.ideal_loop):

- none: a mark leaves the image (outside_along_plan: a projected centre outside it);
- visibility: another plate hides a mark (hiding_parts_along_plan: ray casting);
- both: the status is converged, no mark leaves the image and none is hidden.

Usage (from the repository root):
    PYTHONPATH=. python benchmarks/bench_field_alone.py [--scenario benchmarks/four_plates.yaml]
        [--trials 30] [--seed 0] [--radius-m 0.03] [--tilt-deg 3] [--roll-deg 10] [--verbose]
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
from ivs_drake.scenario import Scenario, load_scenario
from ivs_drake.servo.ideal_loop import hiding_parts_along_plan, outside_along_plan
from ivs_drake.servo.planning import plan_task

DEFAULT_SCENARIO = Path(__file__).with_name("four_plates.yaml")
POTENTIALS = ("none", "visibility", "both")
#: The paper's behaviour per potentials, in words.
BEHAVIOUR = {"none": "a mark leaves the image", "visibility": "another plate hides a mark",
             "both": "converged, nothing out or hidden"}


def judge(scenario: Scenario, potentials: str) -> dict:
    """Stage one's plan for these potentials and its ground truth: status, message,
    reached (the path ends at Y = 0), out (a mark leaves the image at some planned pose),
    hidden_by_other (a mark hidden by another part's plate), hidden (by any plate), and
    whether the paper's behaviour for these potentials holds (on a path that reached)."""
    plan = plan_task(scenario, scenario.desired_image(), scenario.initial_image(), potentials,
                     method="potential-field").plan
    reached = len(plan.Y) > 0 and not np.any(plan.Y[-1])
    parts = hiding_parts_along_plan(scenario, plan.Y)
    own = scenario.mark_part_index()
    out = bool(outside_along_plan(scenario, plan.Y).any())
    hidden_by_other = bool(((parts >= 0) & (parts != own)).any())
    hidden = bool((parts >= 0).any())
    behaviour = {"none": out, "visibility": hidden_by_other,
                 "both": plan.status == "converged" and not out and not hidden}[potentials]
    return {"status": plan.status, "message": plan.message, "reached": reached, "out": out,
            "hidden_by_other": hidden_by_other, "hidden": hidden,
            "behaviour": reached and behaviour}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    parser.add_argument("--trials", type=int, default=30, help="seeded sampler poses")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--radius-m", type=float, default=0.03)
    parser.add_argument("--tilt-deg", type=float, default=3.0)
    parser.add_argument("--roll-deg", type=float, default=10.0)
    parser.add_argument("--verbose", action="store_true", help="every plan's message")
    args = parser.parse_args(argv)
    base = load_scenario(args.scenario)
    ranges = PoseRanges(args.radius_m, args.tilt_deg, args.roll_deg)
    statuses = {p: Counter() for p in POTENTIALS}
    reached = dict.fromkeys(POTENTIALS, 0)
    held = dict.fromkeys(POTENTIALS, 0)
    drawn = 0
    for trial in range(args.trials):
        try:
            scenario, pose = trial_scenario(base, args.seed, trial, ranges)
        except ValueError as error:  # the sampler found no pose showing every mark whole
            print(f"pose {trial:2d}: none drawn ({error})")
            continue
        drawn += 1
        cells = []
        for potentials in POTENTIALS:
            outcome = judge(scenario, potentials)
            statuses[potentials][outcome["status"]] += 1
            reached[potentials] += outcome["reached"]
            held[potentials] += outcome["behaviour"]
            flags = [name for name in ("out", "hidden") if outcome[name]]
            cells.append(f"{potentials}: {outcome['status']}"
                         f"{'' if outcome['reached'] else ' (not reached)'}"
                         f"{' [' + ', '.join(flags) + ']' if flags else ''}"
                         f"{' -- NOT the paper behaviour' if outcome['reached'] and not outcome['behaviour'] else ''}")
            if args.verbose:
                cells[-1] += f"\n      {outcome['message']}"
        print(f"pose {trial:2d} (offset {pose.offset_m:.3f} m, tilt {pose.tilt_deg:.1f} deg, "
              f"roll {pose.roll_deg:+.1f} deg): " + "; ".join(cells))
    print(f"{Path(args.scenario).name}: {drawn} of {args.trials} poses drawn (seed {args.seed}, "
          f"radius {args.radius_m} m, tilt {args.tilt_deg} deg, roll {args.roll_deg} deg)")
    for potentials in POTENTIALS:
        counts = ", ".join(f"{status} {n}" for status, n in statuses[potentials].most_common())
        print(f"  {potentials:10s} statuses: {counts}; field reached the goal "
              f"{reached[potentials]}; of which {BEHAVIOUR[potentials]}: {held[potentials]}")


if __name__ == "__main__":
    main()
