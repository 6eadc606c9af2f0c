"""What stage one's planner is given and gives back: its parameters (:class:`PlannerParams`,
the paper's alpha, xi, l, gamma, chi, eps and the detection of stalls) and its result
(:class:`Plan`, one row per configuration Y_k, with the statuses of :data:`PLAN_STATUSES`).
The planner itself is :mod:`.planner` (paper sec. 2, 3.2-3.5); the global stage
(:mod:`.global_planner`) returns the same Plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Plan outcomes. "converged": the path reached Y = 0. The others are failures;
# "border_margin": a mark comes within the border margin, every mark staying in the image
# (docs/method.md sec. 10.1).
PLAN_STATUSES = ("converged", "fov_exit", "border_margin", "occluded", "unreachable",
                 "local_minimum", "diverged", "timeout", "reconstruction_failed",
                 "reconstruction_ambiguous")


def _require(ok: bool, name: str, requirement: str, value) -> None:
    """ValueError "NAME: must be REQUIREMENT, got VALUE" unless ok (the scenario's loader
    reports it at that field, e.g. ``planner.gamma``)."""
    if not ok:
        raise ValueError(f"{name}: must be {requirement}, got {value}")


@dataclass(frozen=True)
class StallTest:
    """A stall (docs/method.md sec. 9.7): the net displacement of Y over the last
    window_steps steps below fraction times the path length over them (fraction *
    window_steps * eps with a constant step)."""

    window_steps: int = 20
    fraction: float = 0.2

    def __post_init__(self):
        for name in ("window_steps", "fraction"):
            _require(getattr(self, name) > 0, name, "> 0", getattr(self, name))


@dataclass(frozen=True)
class LocalMinimumEscape:
    """The paper's local-minimum escape (sec. 2): after a stall, gamma and chi times
    gain_factor for `steps` steps; tried at most max_attempts times."""

    gain_factor: float = 10.0
    steps: int = 20
    max_attempts: int = 3

    def __post_init__(self):
        for name in ("gain_factor", "steps"):
            _require(getattr(self, name) > 0, name, "> 0", getattr(self, name))
        _require(self.max_attempts >= 0, "max_attempts", ">= 0", self.max_attempts)


@dataclass(frozen=True)
class PlannerParams:
    """The potential field's tunable parameters (the scenario's ``planner`` section,
    :class:`ivs_drake.scenario.PlannerConfig`, extends them). Checked on construction
    (ValueError naming the field).

    Attributes:
        alpha_px: visibility influence margin alpha (pixels): V_fs = 0 when every point is
            at least alpha inside the image (set C of sec. 3.5.1); its wall stands at the
            border constraint's margin (module docstring), which alpha must exceed.
        xi_px, l_px: occlusion distance xi (the paper's d_min) and influence l (pixels):
            V_os = 0 when every guarded distance is >= xi + l (set O of sec. 3.5.2); xi is
            also the occlusion constraint's threshold (the same scenario field).
        gamma, chi: gains of the visibility and occlusion forces (eq. 7).
        eps: step length in Y (d*-scaled metres and radians mixed, eq. 1).
        max_steps: step budget before the status "timeout".
        divergence_factor: |Y| > divergence_factor |Y_i| is a divergence (> 1).
        stall: when the path has stalled (:class:`StallTest`).
        escape: the local-minimum escape tried then (:class:`LocalMinimumEscape`).
        max_halvings: step halvings tried before a barrier is declared impassable (>= 0).
        max_step_growth: eps_k of eq. 1 may grow up to this times eps where the force
            keeps its direction (:meth:`_Model.step_length`), in [1, 100]; 1 keeps
            eps_k = eps, as in the paper.
    """

    alpha_px: float
    xi_px: float
    l_px: float
    gamma: float
    chi: float
    eps: float
    max_steps: int
    divergence_factor: float
    stall: StallTest = StallTest()
    escape: LocalMinimumEscape = LocalMinimumEscape()
    max_halvings: int = 10
    max_step_growth: float = 4.0

    def __post_init__(self):
        for name in ("alpha_px", "xi_px", "l_px", "gamma", "chi", "eps", "max_steps"):
            _require(getattr(self, name) > 0, name, "> 0", getattr(self, name))
        _require(self.divergence_factor > 1, "divergence_factor", "> 1", self.divergence_factor)
        _require(self.max_halvings >= 0, "max_halvings", ">= 0", self.max_halvings)
        _require(1.0 <= self.max_step_growth <= 100.0, "max_step_growth", "in [1, 100]",
                 self.max_step_growth)


@dataclass(frozen=True)
class Plan:
    """A planned path and its diagnostics, one row per configuration Y_k.

    Attributes:
        status: one of PLAN_STATUSES; message: why, in one sentence.
        Y: (N, 6) configurations, Y_0 = Y_i, Y_{N-1} = 0 when converged.
        s: (N, n, 2) predicted pixel features; rho: (N, n) predicted Z_j / d*.
        border_margin_px: (N,) smallest distance of any feature to the image border.
        occlusion_distance_px: (N, P) signed distance of each guarded mark to its part.
        escapes: local-minimum escapes tried; time_s: planning time (wall clock).
        stage: "potential_field" (stage one, this module) or "global"
            (:mod:`.global_planner`). guarded_pairs: the (mark, part) pairs (0-based) of
            occlusion_distance_px's columns.
        check: the dense verdict on the path (:class:`.constraint_params.PathCheck`), None
            when the path was not checked. global_stage: the global stage's figures
            (method, iterations, restarts, time_s, ...), None when it did not run.
        stage_one: {"status", "message"} of stage one when another stage produced the plan.
        warnings: what the plan was accepted despite (e.g. the arm could not follow it at
            some d* scales of the uncertainty range).
        executable: whether a run may follow it (None: when status is "converged"). A plan
            that reached the goal but fails a constraint its potentials do not enforce (the
            paper's Fig. 5 and 6) has that constraint's status and is still executable.
    """

    status: str
    message: str
    Y: np.ndarray
    s: np.ndarray
    rho: np.ndarray
    border_margin_px: np.ndarray
    occlusion_distance_px: np.ndarray
    escapes: int
    time_s: float
    stage: str = "potential_field"
    guarded_pairs: tuple = ()
    check: object = None
    global_stage: dict | None = None
    stage_one: dict | None = None
    warnings: tuple = ()
    executable: bool | None = None

    @property
    def iterations(self) -> int:
        """Number of planning steps taken (0 for a plan that never started)."""
        return max(self.Y.shape[0] - 1, 0)

    @property
    def ok(self) -> bool:
        """Whether a run may follow the plan (see ``executable``)."""
        return self.status == "converged" if self.executable is None else self.executable


def failed_plan(status: str, message: str, n_marks: int, n_pairs: int) -> Plan:
    """A plan that could not start (no configuration), e.g. when the reconstruction failed."""
    return Plan(status, message, np.zeros((0, 6)), np.zeros((0, n_marks, 2)),
                np.zeros((0, n_marks)), np.zeros(0), np.zeros((0, n_pairs)), 0, 0.0)
