"""From a scenario and two images to a planned image trajectory (phases a-c of sec. 1).

This is the method as the robot runs it, with only what it may know: the intrinsics,
the desired image s*, the initial image s_i, which marks lie on the reference plane,
which (mark, part) pairs to guard, and the rough estimate of d*. No 3D model is used.
"""

from __future__ import annotations

from dataclasses import dataclass

from .choices import POTENTIALS
from .core.planner import Plan, PlannerParams, failed_plan, plan_path
from .core.reconstruction import Reconstruction, reconstruct
from .core.timing import ImageTrajectory, timing_law
from .scenario import Scenario


@dataclass(frozen=True)
class PlannedTask:
    """The reconstruction (None when it failed), the plan and, when the plan reached the
    goal, its timing law."""

    recon: Reconstruction | None
    plan: Plan
    trajectory: ImageTrajectory | None


def planner_params(scenario: Scenario, potentials: str | None = None) -> PlannerParams:
    """PlannerParams from the scenario; ``potentials`` overrides scenario.planner.potentials:
    "both" (Fig. 7), "visibility" (Fig. 6) or "none" (Fig. 5, attraction only)."""
    potentials = scenario.planner.potentials if potentials is None else potentials
    if potentials not in POTENTIALS:
        raise ValueError(f"potentials must be one of {POTENTIALS}, got {potentials!r}")
    cfg, cam = scenario.planner, scenario.camera
    return PlannerParams(
        width_px=cam.width_px, height_px=cam.height_px,
        alpha_px=cfg.alpha_px, xi_px=cfg.xi_px, l_px=cfg.l_px,
        gamma=cfg.gamma, chi=cfg.chi, eps=cfg.eps,
        use_visibility=potentials in ("both", "visibility"),
        use_occlusion=potentials == "both",
        guarded_pairs=tuple(scenario.guarded_pair_indices()),
        part_points=tuple(tuple(int(i) for i in part) for part in scenario.part_points()),
        max_steps=cfg.max_steps,
        stall_window_steps=cfg.stall.window_steps, stall_fraction=cfg.stall.fraction,
        divergence_factor=cfg.divergence_factor,
        escape_gain=cfg.escape.gain_factor, escape_steps=cfg.escape.steps,
        max_escapes=cfg.escape.max_attempts, max_halvings=cfg.max_halvings,
    )


def plan_task(scenario: Scenario, s_star, s_initial, potentials: str | None = None) -> PlannedTask:
    """Reconstruct (sec. 3.1), plan (sec. 3.2-3.5) and time (sec. 4) the image trajectory.

    Args:
        s_star: (n, 2) desired image (pixels), s_initial: (n, 2) initial image.
    """
    K = scenario.camera.intrinsics().K
    try:
        recon = reconstruct(s_star, s_initial, K, plane_idx=scenario.reference_indices())
    except ValueError as error:  # e.g. a pure rotation: n* and the depths are undetermined
        plan = failed_plan("reconstruction_failed", f"reconstruction: {error}",
                           len(scenario.mark_ids()), len(scenario.guarded_pair_indices()))
        return PlannedTask(None, plan, None)
    plan = plan_path(recon, K, planner_params(scenario, potentials))
    trajectory = None
    if plan.ok:
        trajectory = timing_law(plan.Y, plan.s, plan.rho, scenario.camera.period_s)
    return PlannedTask(recon, plan, trajectory)

