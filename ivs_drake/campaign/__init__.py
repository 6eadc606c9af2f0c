"""Campaigns: every controller from many random initial poses.

    from ivs_drake.campaign import PoseRanges, run_campaign, write_outputs
    rows = run_campaign(load_scenario("paper"), trials=20, seed=0, mode="ideal",
                        controllers=None, ranges=PoseRanges(radius_m=0.05))
    write_outputs(rows, params, "out/campaign")

:mod:`.sampling` documents the distribution of the initial poses and the seeding,
:mod:`.runner` the orchestration (:mod:`.trials` one trial, :mod:`.local_pool` and
:mod:`.dask_pool` where they run), :mod:`.rows` the rows and success, :mod:`.summary` the output files, :mod:`.store` the
folder of a running campaign, :mod:`.scheduler` a Dask scheduler's address, :mod:`.sweeps` the
robustness sweeps (``run_campaign(..., levels=sweep_levels(scenario, ["dstar"]))``).
"""

from .columns import COLUMNS
from .rows import row_key
from .runner import run_campaign
from .sampling import PoseRanges, draw_initial_pose, trial_scenario
from .scheduler import connect_scheduler, scheduler_address
from .summary import campaign_params, summarize, summarize_sweeps, write_outputs
from .sweeps import SWEEPS, Level, sweep_levels
from .trials import CampaignError, run_trial

__all__ = ["COLUMNS", "SWEEPS", "CampaignError", "Level", "PoseRanges", "campaign_params",
           "connect_scheduler", "draw_initial_pose", "row_key", "run_campaign", "run_trial",
           "scheduler_address", "summarize", "summarize_sweeps", "sweep_levels",
           "trial_scenario", "write_outputs"]
