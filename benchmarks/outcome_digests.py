"""Digests of the built-in runs' and two campaign seeds' outcomes, to compare two versions.

A change that should keep every outcome (a refactor, a speed-up) must print the same lines
before and after it; run this script in both checkouts and diff the outputs:

    python benchmarks/outcome_digests.py [--no-rendered] > digests.txt

Each run line gives its status, frame count and the SHA-1 of the logged features s and
camera twists T_c (every byte of every frame). The 15 runs: the three built-in scenarios
with the planned law in the no-Drake loop, the Drake ideal loop and the rendered loop (9);
the paper scenario's four classic laws in the Drake ideal loop (4); the paper's Fig. 5 and
Fig. 6 potentials (none, visibility) in the Drake ideal loop (2). Each campaign line gives
the SHA-1 of its rows' outcomes (trial, controller, status, final error, frames) for
`campaign paper --trials 10 --mode ideal` at seeds 0 and 1.
"""

from __future__ import annotations

import argparse
import hashlib
import json

import numpy as np

from ivs_drake.campaign import PoseRanges, run_campaign
from ivs_drake.drake.run import run_drake
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.ideal_loop import run_ideal

SCENARIOS = ("paper", "rotation170", "large_motion")
CLASSIC_LAWS = ("ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs")


def log_digest(result) -> str:
    """'status frames sha1(s) sha1(T_c)' of a RunResult."""
    parts = [result.status, str(len(result.log["s"]))]
    for key in ("s", "T_c"):
        array = np.ascontiguousarray(np.asarray(result.log.get(key, []), dtype=float))
        parts.append(hashlib.sha1(array.tobytes()).hexdigest()[:12])
    return " ".join(parts)


def runs(rendered: bool):
    """(label, thunk) of the 15 runs (the rendered ones left out without ``rendered``)."""
    for name in SCENARIOS:
        yield f"{name} no-drake planned", lambda n=name: run_ideal(load_scenario(n), "planned")
        yield f"{name} drake-ideal planned", lambda n=name: run_drake(
            load_scenario(n), mode="ideal", controller="planned")
        if rendered:
            yield f"{name} drake-rendered planned", lambda n=name: run_drake(
                load_scenario(n), mode="rendered", controller="planned")
    for law in CLASSIC_LAWS:
        yield f"paper drake-ideal {law}", lambda w=law: run_drake(
            load_scenario("paper"), mode="ideal", controller=w)
    for potentials in ("none", "visibility"):
        yield f"paper drake-ideal planned potentials={potentials}", lambda p=potentials: \
            run_drake(load_scenario("paper"), mode="ideal", controller="planned",
                      potentials=p)


def campaign_digest(seed: int, trials: int) -> str:
    rows = run_campaign(load_scenario("paper"), trials=trials, seed=seed, mode="ideal",
                        ranges=PoseRanges(), workers=2)
    keys = ("trial", "controller", "status", "final_error_px", "frames")
    table = sorted(json.dumps([row.get(k) for k in keys], default=str) for row in rows)
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    return (f"{hashlib.sha1(''.join(table).encode()).hexdigest()[:12]} "
            f"{json.dumps(counts, sort_keys=True)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-rendered", action="store_true", help="skip the rendered runs")
    parser.add_argument("--trials", type=int, default=10, help="trials per campaign seed")
    args = parser.parse_args()
    for label, thunk in runs(not args.no_rendered):
        print(f"{label}: {log_digest(thunk())}", flush=True)
    for seed in (0, 1):
        print(f"campaign paper seed {seed}: {campaign_digest(seed, args.trials)}", flush=True)


if __name__ == "__main__":
    main()
