"""Instructions per video frame of the ideal loops, counted by callgrind.

Wall times on these shared 2-core machines drift by a factor of two from one minute to the
next; the number of instructions a loop executes does not. This script counts them, so
that two versions of the code compare without the machine's noise: ``--against DIR`` (a
checkout of another version, e.g. ``git worktree add --detach DIR HEAD~3``) counts that
one too and prints the ratio. It prints, for the built-in `paper` scenario's Fig. 7 run
(planned law), instructions per frame of:

- the no-Drake ideal loop (:func:`ivs_drake.servo.ideal_loop.run_ideal`);
- the Drake diagram in ideal mode (:func:`ivs_drake.drake.run.run_drake`, mode "ideal");
- with ``--campaign-trials N``, a campaign worker: a fresh process that imports what a
  worker imports, then runs trials 0 .. N-1 of the default campaign (seed 0, every
  controller, ideal mode), against one that only imports (the imports, the runs, in all).

Each loop is counted as the difference between a child process that runs it whole and one
that stops where the loop would start (same imports, set-up and plan), both after one
warm-up run, under ``valgrind --tool=callgrind`` (about a minute each; the pairs run side
by side). Needs valgrind (``apt-get install valgrind``); instructions are those of the
user-space code: Python, numpy, Drake.

    python benchmarks/bench_instructions.py [--against DIR] [--runs N] [--campaign-trials N]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

#: The children: the loop named by argv[1] run argv[2] times after a warm-up; with
#: argv[3] == "setup" it stops where the video-rate loop would start.
CHILD = """
import sys
from ivs_drake.scenario import load_scenario
loop, runs, part = sys.argv[1], int(sys.argv[2]), sys.argv[3]
scenario = load_scenario("paper")
if loop == "no-drake":
    from ivs_drake.servo import ideal_loop as module
    run, stop = (lambda: module.run_ideal(scenario)), "_servo"
else:
    from ivs_drake.drake import run as module
    run, stop = (lambda: module.run_drake(scenario, mode="ideal")), "_simulate"
frames = len(run().log["t_s"])  # the warm-up run
if part == "setup":
    setattr(module, stop, lambda *args, **kwargs: ("converged", "set-up only"))
for _ in range(runs):
    run()
print("frames", frames)
"""
LOOPS = {"no-drake": "no-Drake ideal loop", "drake": "Drake diagram, ideal mode"}
#: A campaign worker's child: its imports, then trials 0 .. argv[1] - 1 (0: imports only).
WORKER = """
import sys
from ivs_drake.campaign import PoseRanges
from ivs_drake.campaign.runner import check_controllers
from ivs_drake.campaign.trials import TrialTask, run_trial
from ivs_drake.drake.run import run_drake  # noqa: F401 (what a trial imports)
from ivs_drake.report.metrics import run_metrics  # noqa: F401
from ivs_drake.scenario import load_scenario
trials = int(sys.argv[1])
scenario = load_scenario("paper")
for trial in range(trials):
    for controller in check_controllers(None):
        run_trial(TrialTask(scenario=scenario, seed=0, trial=trial, controller=controller,
                            mode="ideal", ranges=PoseRanges()))
print("frames", trials)
"""


def count(checkout: Path, loop: str, runs: int, part: str) -> tuple[int, int]:
    """(instructions, frames per run) of one loop child under callgrind."""
    return _callgrind(checkout, CHILD, (loop, str(runs), part), f"the {part} child of the "
                      f"{loop} loop")


def _callgrind(checkout: Path, code: str, argv, what: str) -> tuple[int, int]:
    """(instructions, the number after "frames" in its output) of ``python -c code argv``
    under callgrind, the package taken from ``checkout``; SystemExit naming ``what`` when
    the child fails. The child runs in ``checkout``: ``python -c`` puts its working
    directory first on sys.path, before PYTHONPATH."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    done = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
         "-c", code, *argv], env=env, cwd=checkout, capture_output=True, text=True,
        check=False)
    collected = re.search(r"Collected : (\d+)", done.stderr)
    frames = re.search(r"frames (\d+)", done.stdout)
    if done.returncode != 0 or collected is None or frames is None:
        raise SystemExit(f"{what} failed: "
                         f"{(done.stderr.strip().splitlines() or ['no output'])[-1]}")
    return int(collected.group(1)), int(frames.group(1))


def worker(checkout: Path, trials: int, pool) -> tuple[int, int]:
    """(instructions of a campaign worker's imports, of its ``trials`` trials) in
    ``checkout``."""
    imports, full = pool.map(lambda n: _callgrind(checkout, WORKER, (str(n),),
                                                  f"the campaign worker child ({n} trials)")[0],
                             (0, trials))
    return imports, full - imports


def per_frame(checkout: Path, loop: str, runs: int, pool) -> tuple[float, int]:
    """(instructions per frame of ``loop`` in ``checkout``, frames a run)."""
    full, setup = pool.map(lambda part: count(checkout, loop, runs, part), ("full", "setup"))
    return (full[0] - setup[0]) / (runs * full[1]), full[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, default=None,
                        help="another checkout to count too, and compare with")
    parser.add_argument("--runs", type=int, default=2, help="runs counted per child")
    parser.add_argument("--campaign-trials", type=int, default=0,
                        help="also count a campaign worker running this many trials")
    args = parser.parse_args()
    here = Path(__file__).resolve().parents[1]
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    if args.campaign_trials < 0:
        parser.error("--campaign-trials must be >= 0")
    if args.against is not None and not (args.against / "ivs_drake").is_dir():
        parser.error(f"--against {args.against} holds no ivs_drake package")
    if shutil.which("valgrind") is None:
        parser.error("valgrind is not installed (apt-get install valgrind)")
    print(f"instructions per frame (callgrind, {args.runs} runs a child), {here}"
          + (f" against {args.against}" if args.against else ""))
    with ThreadPoolExecutor(max_workers=2) as pool:
        for loop, label in LOOPS.items():
            mine, frames = per_frame(here, loop, args.runs, pool)
            line = f"  {label} ({frames} frames a run): {mine / 1e6:.3f} million"
            if args.against is not None:
                theirs, _ = per_frame(args.against, loop, args.runs, pool)
                line += f", against {theirs / 1e6:.3f}: ratio {mine / theirs:.3f}"
            print(line)
        if args.campaign_trials:
            print(_worker_line(here, args.against, args.campaign_trials, pool))


def _worker_line(here: Path, against: Path | None, trials: int, pool) -> str:
    """The printed figures of a campaign worker (billions of instructions)."""
    mine = worker(here, trials, pool)
    line = (f"  campaign worker, imports then trials 0-{trials - 1} (seed 0, every "
            f"controller): {sum(mine) / 1e9:.2f} billion (imports {mine[0] / 1e9:.2f}, "
            f"trials {mine[1] / 1e9:.2f})")
    if against is not None:
        theirs = worker(against, trials, pool)
        line += (f", against {sum(theirs) / 1e9:.2f} ({theirs[0] / 1e9:.2f}, "
                 f"{theirs[1] / 1e9:.2f}): ratio {sum(mine) / sum(theirs):.3f}")
    return line

if __name__ == "__main__":
    main()
