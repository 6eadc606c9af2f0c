"""The scenario's planner section: the potential field, and its constraints and global stage.

``planner`` (:class:`PlannerConfig`) holds the potential field's parameters and how the
planner is used; ``planner.constraints`` (:class:`PathConstraintConfig`) the hard
constraints every planned path must meet (:mod:`ivs_drake.core.path_constraints`);
``planner.global_stage`` (:class:`GlobalStageConfig`) the global stage's search
(:mod:`ivs_drake.core.global_planner`).
Units are in the names; Y distances are in d*-scaled metres plus radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from ..core._checks import in_range, interval_text
from ..core.global_planner import GlobalParams
from ..core.plan import PlannerParams
from .choices import GlobalMethod, Planner, Potentials
from .typed_yaml import FieldError


def _check_range(obj, name: str, low: float, high: float = math.inf, *,
                 low_open: bool = False) -> None:
    """FieldError "NAME: must be finite and BOUNDS, got VALUE" unless obj's field ``name`` is
    a finite number within them (:func:`ivs_drake.core._checks.in_range`)."""
    value = getattr(obj, name)
    if not in_range(value, low, high, low_open=low_open):
        raise FieldError(name, f"must be finite and "
                         f"{interval_text(low, high, low_open=low_open)}, got {value!r}")


STEP_RANGE = (0.01, 10.0)  # global_stage.step (Y units)
MAX_ITERATIONS = 100_000  # global_stage.max_iterations (the default: 3000)
MAX_SHORTCUT_ATTEMPTS = 10_000  # global_stage.shortcut_attempts (the default: 40)
MAX_SMOOTHING_PASSES = 1_000  # global_stage.smoothing_passes (the default: 30)


@dataclass(frozen=True)
class PathConstraintConfig:
    """The constraints of every planned path (docs/method.md, "Constraints").

    border_margin_px: every mark at least this far inside the image. The guarded marks stay
    at least planner.xi_px from their parts' hulls. min_depth_ratio: every predicted depth
    Z / d* at least this. max_view_angle_deg: every mark of a part seen at most this far from
    the part's normal (from its front; a disk seen edge-on is lost by the extractor).
    relax_distance: over this Y distance from the start (goal), a threshold that the start
    (goal) image violates rises from that image's value less relax_tolerance_px (or
    relax_tolerance_deg) to its nominal value. check_step_px: a path is checked at samples
    no mark moves more than this between.
    """

    border_margin_px: float = 10.0
    min_depth_ratio: float = 0.05
    max_view_angle_deg: float = 75.0
    relax_distance: float = 0.2
    relax_tolerance_px: float = 1.0
    relax_tolerance_deg: float = 1.0
    check_step_px: float = 1.0

    def __post_init__(self):
        _check_range(self, "border_margin_px", 0.0)
        _check_range(self, "min_depth_ratio", 0.0, low_open=True)
        _check_range(self, "max_view_angle_deg", 0.0, 90.0, low_open=True)
        _check_range(self, "relax_distance", 0.0, low_open=True)
        _check_range(self, "relax_tolerance_px", 0.0)
        _check_range(self, "relax_tolerance_deg", 0.0, 90.0)
        _check_range(self, "check_step_px", 0.01, 100.0)


@dataclass(frozen=True)
class GlobalStageConfig(GlobalParams):
    """The global planning stage (docs/method.md sec. 10.3): the search's parameters
    (:class:`ivs_drake.core.global_planner.GlobalParams`: step, goal_bias, box_margin,
    box_back, max_iterations, max_time_s, shortcut_attempts, smoothing_passes,
    look_at_fraction, look_at_tilt_deg, aim_steps) and how the planner uses it.

    method: "rrt-connect" (the one measured best; see the README). buffer_px, buffer_deg:
    the search tightens the pixel and angle thresholds by these, the path is accepted on
    the nominal ones. restarts: further searches (seeds seed + 1, ...) when a path is
    refused (e.g. by the arm's joint-path check), new trees each, or when a search runs out
    of max_iterations, growing its trees on. seed: of the first search.

    Bounds (a search within them ends in minutes; the defaults take about a second): step
    within STEP_RANGE (0.01 to 10: a connection toward a sample takes distance / step
    checked steps), max_iterations <= MAX_ITERATIONS (100 000; each iteration looks for the
    nearest of every node so far), shortcut_attempts <= MAX_SHORTCUT_ATTEMPTS (10 000),
    smoothing_passes <= MAX_SMOOTHING_PASSES (1 000; a pass checks every point of the
    path), max_time_s <= 3600, restarts <= 100.
    """

    method: GlobalMethod = "rrt-connect"
    buffer_px: float = 3.0
    buffer_deg: float = 2.0
    restarts: int = 5
    seed: int = 0

    def __post_init__(self):
        super().__post_init__()
        _check_range(self, "step", *STEP_RANGE)
        _check_range(self, "max_iterations", 1, MAX_ITERATIONS)
        _check_range(self, "shortcut_attempts", 0, MAX_SHORTCUT_ATTEMPTS)
        _check_range(self, "smoothing_passes", 0, MAX_SMOOTHING_PASSES)
        if self.max_time_s is not None:
            _check_range(self, "max_time_s", 0.0, 3600.0, low_open=True)
        _check_range(self, "buffer_px", 0.0, 100.0)
        _check_range(self, "buffer_deg", 0.0, 45.0)
        _check_range(self, "restarts", 0, 100)
        _check_range(self, "seed", 0, 2**32 - 1)


EPS_RANGE = (1e-4, 1.0)  # planner.eps (a path of length L is resampled at L / eps points)
MAX_STEPS = 1_000_000  # planner.max_steps
MAX_HALVINGS = 64  # planner.max_halvings (eps / 2**64 is below a double's resolution of Y)


@dataclass(frozen=True)
class PlannerConfig(PlannerParams):
    """Path planning in Y = [t; theta*u] (docs/method.md): the potential field's parameters
    (:class:`ivs_drake.core.plan.PlannerParams`: alpha_px, xi_px, l_px, gamma, chi, eps,
    max_steps, divergence_factor, stall, escape, max_halvings, max_step_growth) and how the
    planner is used.

    method: "auto" (the paper's potential field, then the global stage when it fails),
    "potential-field" (stage one alone) or "global" (the global stage alone).
    guarded_pairs: [mark_id, part_name] pairs whose occlusion distance is guarded, or
    "auto": every (mark, part) pair whose mark lies behind the part's plane, found from
    the reconstruction (:func:`ivs_drake.core.guarded_pairs.auto_guarded_pairs`).
    potentials: the repulsive potentials (:data:`ivs_drake.scenario.choices.POTENTIALS`).
    constraints: the hard constraints of every plan; global_stage: the global search.

    Every field has a default, the paper's values (paper.yaml): alpha_px 40, xi_px 37,
    l_px 20, gamma 1e4, chi 1e3, eps 0.01, max_steps 5000, divergence_factor 3, the core's
    stall test, escape and step control, guarded_pairs "auto", potentials "both".
    Bounds: constraints.border_margin_px < alpha_px < half the smaller image side (checked
    against the camera: :func:`.consistency.check_image_margins`); eps within EPS_RANGE
    (1e-4 to 1); max_steps <= MAX_STEPS (10**6); max_halvings <= MAX_HALVINGS (64);
    guarded_pairs name known marks and parts, each pair once.
    """

    alpha_px: float = 40.0
    xi_px: float = 37.0
    l_px: float = 20.0
    gamma: float = 1e4
    chi: float = 1e3
    eps: float = 0.01
    max_steps: int = 5000
    divergence_factor: float = 3.0
    guarded_pairs: Literal["auto"] | tuple[tuple[int, str], ...] = "auto"
    potentials: Potentials = "both"
    method: Planner = "auto"
    constraints: PathConstraintConfig = PathConstraintConfig()
    global_stage: GlobalStageConfig = GlobalStageConfig()

    def __post_init__(self):
        super().__post_init__()
        low, high = EPS_RANGE
        if not low <= self.eps <= high:
            raise FieldError("eps", f"must be in [{low:g}, {high:g}] (Y units), got {self.eps}")
        for name, high in (("max_steps", MAX_STEPS), ("max_halvings", MAX_HALVINGS)):
            if getattr(self, name) > high:
                raise FieldError(name, f"must be <= {high}, got {getattr(self, name)}")
