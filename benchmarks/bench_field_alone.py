"""Stage one alone (the paper's potential field) off the paper's target.

Over seeded initial poses drawn by the campaign's sampler (ivs_drake.campaign.sampling)
around a scenario's initial pose, plans with ``method="potential-field"`` for the
potentials none, visibility and both, from ideal images (scenario.project_marks; no Drake),
and counts the paper's three behaviours on the poses where the field reaches the goal:

- none: the plan leaves the image (status fov_exit, a predicted mark outside the image);
- visibility: another plate hides a mark (status occluded; ground truth: ray casting of
  the planned poses placed at the true d*, ivs_drake.servo.ideal_loop.hidden_along_plan);
- both: a safe plan (status converged, nothing hidden by the ground truth).

Usage (from the repository root): PYTHONPATH=. python benchmarks/bench_field_alone.py [--scenario benchmarks/four_plates.yaml]
[--poses 12] [--seed 0] [--radius-m 0.03] [--tilt-deg 3] [--roll-deg 25]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ivs_drake.campaign.sampling import PoseRanges, trial_scenario
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.ideal_loop import hidden_along_plan
from ivs_drake.servo.planning import plan_task

DEFAULT_SCENARIO = Path(__file__).with_name("four_plates.yaml")
#: The paper's behaviour per potentials: (status, a mark hidden by the ground truth).
EXPECTED = {"none": ("fov_exit", None), "visibility": ("occluded", True),
            "both": ("converged", False)}


def judge(scenario) -> dict:
    """Per potentials, (reached the goal, status, hidden by the ground truth, message)."""
    out = {}
    for potentials in EXPECTED:
        plan = plan_task(scenario, scenario.desired_image(), scenario.initial_image(),
                         potentials, method="potential-field").plan
        reached = len(plan.Y) > 0 and not np.any(plan.Y[-1])
        hidden = bool(hidden_along_plan(scenario, plan.Y).any()) if reached else None
        out[potentials] = (reached, plan.status, hidden, plan.message)
    return out


def expected(potentials: str, outcome) -> bool:
    """Whether a reached plan shows the paper's behaviour for these potentials."""
    _, status, hidden = outcome[:3]
    want_status, want_hidden = EXPECTED[potentials]
    return status == want_status and (want_hidden is None or hidden == want_hidden)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    parser.add_argument("--poses", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--radius-m", type=float, default=0.03)
    parser.add_argument("--tilt-deg", type=float, default=3.0)
    parser.add_argument("--roll-deg", type=float, default=25.0)
    parser.add_argument("--verbose", action="store_true", help="every plan's message")
    args = parser.parse_args(argv)
    base = load_scenario(args.scenario)
    ranges = PoseRanges(args.radius_m, args.tilt_deg, args.roll_deg)
    counts = {p: [0, 0] for p in EXPECTED}  # reached, of which the expected behaviour
    for trial in range(args.poses):
        try:
            scenario, pose = trial_scenario(base, args.seed, trial, ranges)
        except ValueError as error:  # the sampler found no pose showing every mark whole
            print(f"pose {trial:2d}: none drawn ({error})")
            continue
        outcomes = judge(scenario)
        cells = []
        for potentials, outcome in outcomes.items():
            reached, status, hidden, message = outcome
            counts[potentials][0] += reached
            counts[potentials][1] += reached and expected(potentials, outcome)
            cells.append(f"{potentials}: {status}{'' if reached else ' (not reached)'}"
                         f"{' hidden' if hidden else ''}")
            if args.verbose:
                print(f"    {potentials}: {message}")
        print(f"pose {trial:2d} (offset {pose.offset_m:.3f} m, roll {pose.roll_deg:+.1f} deg): "
              + "; ".join(cells))
    print(f"{args.poses} poses, seed {args.seed}, {Path(args.scenario).name}:")
    for potentials, (reached, good) in counts.items():
        want = EXPECTED[potentials][0]
        print(f"  {potentials:10s} reached the goal {reached:2d}, of which {want} {good:2d}")


if __name__ == "__main__":
    main()
