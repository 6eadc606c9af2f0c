"""The modified potential-field planner in Y = [t; theta*u] (paper sec. 2, 3.2-3.5).

Transition (eq. 1): Y_{k+1} = Y_k + eps_k F(Y_k) / |F(Y_k)|, with the total force
(eq. 7) F = F_Y + gamma F_fs + chi F_os: attraction F_Y = -Y (eq. 17) and the image
forces F_s = -(L M)^+ grad_s V_s^T (eqs. 6, 8) of the visibility potential V_fs
(eq. 18) and the self-occlusion potential V_os (eqs. 21-22). The image at each Y_k is
predicted from the scaled Euclidean reconstruction (eqs. 13-16); no 3D model is used.

What the paper leaves out (docs/method.md): the path ends when |Y| <= eps; a step that
would cross a barrier or put a point behind the camera is halved; stalls and divergence
are detected and an escape favouring the repulsive forces is tried before reporting
failure.

Barriers (docs/method.md sec. 5, 10.1). Each repulsive potential is the soft form of a path
constraint of :mod:`.path_constraints`, and its wall stands where that constraint's
threshold does, taken from the constraint itself (:meth:`.PathConstraints.thresholds`):
h_j(Y), the border margin ``border_margin_px`` for mark j's distance to a border (from
its centre, :func:`.potentials.border_distances`), xi (the paper's d_min) for a guarded
pair's distance to its part's hull, both relaxed near the start and the goal exactly as the
check relaxes them. The visibility potential is phi(delta_jb - h_j; a_jb - h_j), zero from
a_jb = min(alpha, delta_jb(goal)) on; the occlusion potential phi(delta_k - h_k; e_k - h_k),
zero from e_k = min(xi + l, delta_k(goal)) on (an influence zone is never narrower than
``check_step_px``). The goal is then outside every influence zone (a minimum of the
potential). A step is kept only when the dense check of the constraints passes on it
(the same samples as :meth:`.PathConstraints.check_path`'s), else halved: a path that
reaches the goal meets the border and occlusion constraints its potentials stand for.
The dense checks are made a batch of steps at a time (DEFERRED_CHECKS): a step that fails
its check is taken again from the state before it, so the path is the one of checking every
step as it is taken.
With the paper's values and goal nothing is relaxed: h = 10 px and 37 px.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .camera import check_intrinsic_matrix
from .constraint_params import ConstraintParams
from .path_constraints import PathConstraints
from .plan import (  # noqa: F401 (re-exported: the planner's data)
    PLAN_STATUSES,
    LocalMinimumEscape,
    Plan,
    PlannerParams,
    StallTest,
    _require,
    failed_plan,
)
from .potentials import GuardedPairs, border_distances, border_margins, visibility_kernel
from .prediction import Y_of, image_jacobian_Y_unchecked, predict_unchecked, prediction_m_star
from .reconstruction import Reconstruction

#: How many steps' dense checks :func:`plan_path` defers and makes in one batch at most
#: (fewer after a step fails its check); the path does not depend on it, its time does.
DEFERRED_CHECKS = 16


class _Model:
    """What the planner evaluates at every step, validated once: the image predicted at
    Y (eqs. 13-16), its Jacobian L M, the barriers and the total force.

    p: the tunable parameters; task: the image, the guarded pairs, the parts and the
    constraints (:func:`plan_path`), of which those with a potential (border: visibility,
    occlusion) are the barriers, judged by ``self.constraints``."""

    def __init__(self, recon: Reconstruction, K, p: PlannerParams, task: ConstraintParams):
        self.p, self.task, self.K = p, task, check_intrinsic_matrix(K)
        self.m_star_h = prediction_m_star(recon, self.K)
        self.n_star, self.kappa, self.rho_star = recon.n_star, recon.kappa, recon.rho_star
        # each repulsive potential is the soft form of a constraint (eqs. 18, 21-22)
        self.use_visibility = "border" in task.active
        self.use_occlusion = "occlusion" in task.active and bool(task.guarded_pairs)
        if self.use_visibility:
            _require(p.alpha_px > task.border_margin_px, "alpha_px",
                     f"> the border margin ({task.border_margin_px} px)", p.alpha_px)
        if self.use_occlusion:
            _require(p.xi_px == task.xi_px, "xi_px",
                     f"the occlusion constraint's xi_px ({task.xi_px})", p.xi_px)
        self.barriers = tuple(name for name, used in (("border", self.use_visibility),
                                                      ("occlusion", self.use_occlusion))
                              if used)
        self.constraints = PathConstraints(recon, self.K, replace(task, active=self.barriers),
                                           Y_of(recon))
        self.width, self.height = task.width_px, task.height_px
        self.pairs = (GuardedPairs(task.guarded_pairs, task.part_points, len(recon.kappa))
                      if task.guarded_pairs else None)
        self.alpha_edge = self.occlusion_edge = None  # the zones' outer edges (relax)

    def relax(self, uv_start, uv_goal) -> str:
        """Check the start and goal images and place the influence zones' outer edges at
        the goal (module docstring); returns why one image cannot be accepted at all ('' when
        both can)."""
        p = self.p
        for name, uv in (("initial", uv_start), ("desired", uv_goal)):
            if self.use_visibility and self.margin(uv) <= 0:
                return f"the {name} image is not safe: a mark is on or outside the border"
            if self.use_occlusion and self.occlusion(uv).min() <= 0:
                return f"the {name} image is not safe: a guarded mark is inside a part's hull"
        self.alpha_edge = np.minimum(p.alpha_px, border_distances(uv_goal, self.width,
                                                                  self.height))
        if self.use_occlusion:
            self.occlusion_edge = np.minimum(p.xi_px + p.l_px, self.occlusion(uv_goal))
        return ""

    def predict(self, Y):
        """(uv (n, 2), rho (n,)); rho <= 0 marks a point predicted behind the camera."""
        return predict_unchecked(Y, self.m_star_h, self.n_star, self.kappa, self.rho_star,
                                 self.K)[:2]

    def margin(self, uv) -> float:
        """Smallest distance of any feature to the image border (negative outside)."""
        return float(border_margins(uv, self.width, self.height).min())

    def occlusion(self, uv) -> np.ndarray:
        """Signed distances (P,) of the guarded marks to their parts' hulls (sec. 9.5)."""
        return self.pairs.distances(uv) if self.pairs else np.zeros(0)

    def zone(self, Y, name: str, edge) -> tuple[np.ndarray, np.ndarray]:
        """(wall, width) of the barrier of the constraint ``name`` at Y (6,): its threshold
        (elements,) and the influence zone's width from there to ``edge``, at least
        check_step_px."""
        wall = self.constraints.thresholds(Y, name)[0]
        if name == "border":
            wall = wall[:, None]  # per mark, the same for its four borders
        return wall, np.maximum(edge - wall, self.task.check_step_px)

    def force(self, Y, uv, rho, repulsive_gain: float = 1.0) -> np.ndarray:
        """F = F_Y + gamma F_fs + chi F_os (eq. 7), the image terms mapped by (L M)^+."""
        p = self.p
        F = -Y
        grad = np.zeros_like(uv)
        if self.use_visibility and self.margin(uv) < p.alpha_px:
            wall, width = self.zone(Y, "border", self.alpha_edge)
            grad += p.gamma * visibility_kernel(uv, self.width, self.height, width, wall)[1]
        if self.use_occlusion:
            wall, width = self.zone(Y, "occlusion", self.occlusion_edge)
            grad += p.chi * self.pairs.potential(uv, wall, width)[1]
        if np.any(grad):
            LM = image_jacobian_Y_unchecked(uv, rho, Y, self.K)
            F = F - repulsive_gain * _least_squares(LM, grad.ravel())
        return F

    def clear(self, uv_a, uv_b) -> bool:
        """Whether the step between the images uv_a and uv_b (n, 2) is clear of the barriers
        by the marks' move (:meth:`.PathConstraints.clear_ends`), from the values the planner
        computes anyway (the occlusion distances at uv_b are kept for the path)."""
        values = {"border": border_margins(np.array([uv_a, uv_b]), self.width, self.height)}
        if self.use_occlusion:
            values["occlusion"] = np.array([self.occlusion(uv_a), self.occlusion(uv_b)])
        jump = float(np.sqrt(((uv_b - uv_a) ** 2).sum(axis=1)).max())
        return self.constraints.clear_ends(values, jump)

    def step_length(self, Y, F, previous) -> float:
        """eps_k of eq. 1: eps where the force turns, growing by a factor 1.25 per step up
        to max_step_growth * eps while its direction holds (cosine to the previous force
        >= 0.995), reset to eps as soon as it turns. The force, and so the path's shape, is
        unchanged; straight stretches are crossed in fewer steps. previous: (F_{k-1},
        eps_{k-1}) or None."""
        p = self.p
        if previous is None or p.max_step_growth <= 1:
            return p.eps
        F_prev, eps_prev = previous
        cos = float(F @ F_prev) / (_norm(F) * _norm(F_prev))
        if cos < 0.995:
            return p.eps
        return max(p.eps, min(1.25 * eps_prev, p.max_step_growth * p.eps,
                              _norm(Y) - p.eps))

    def safe_step(self, Y, uv_Y, step, defer: bool = False):
        """Y + step, halved until no barrier is crossed (sec. 9.4) on the way, by the dense
        check of the barriers' constraints, skipped where both ends are clear of them
        (:meth:`.PathConstraints.clear_ends`); uv_Y: the image (n, 2) at Y. defer: a step
        whose ends are not clear is kept unchecked, for the caller to check later
        (:func:`plan_path` checks such steps in batches). (Y_next, uv, rho, deferred), or
        (None, why the smallest step failed, None, False) when every halving crosses one."""
        for _ in range(self.p.max_halvings + 1):
            Y_next = Y + step
            uv, rho = self.predict(Y_next)
            if rho.min() > 0:
                if not self.barriers or self.clear(uv_Y, uv):
                    return Y_next, uv, rho, False
                if defer:
                    return Y_next, uv, rho, True
                if self.constraints.segment_ok(Y, Y_next):
                    return Y_next, uv, rho, False
            step = step / 2
        if rho.min() <= 0:
            return None, "a mark behind the camera", None, False
        return None, self.constraints.check_path(np.array([Y, Y_next])).violation, None, False


class _State(NamedTuple):
    """The search before step k: what a step whose deferred dense check fails goes back
    to (the path then had k + 1 configurations). previous: (F, eps_k) of step k - 1; gain:
    the repulsive forces' (an escape raises it for escape_left steps); escapes made so far;
    last_stall_check: the step after the last escape."""

    k: int
    Y: np.ndarray
    uv: np.ndarray
    rho: np.ndarray
    previous: tuple | None = None
    gain: float = 1.0
    escape_left: int = 0
    escapes: int = 0
    last_stall_check: int = 0


class _Path:
    """Accumulates the configurations of a plan and their diagnostics."""

    def __init__(self, model: _Model):
        self.model = model
        self.Y, self.s, self.rho, self.margin, self.occ = [], [], [], [], []

    def truncate(self, n: int):
        """Keep the first n configurations only."""
        for values in (self.Y, self.s, self.rho, self.margin, self.occ):
            del values[n:]

    def append(self, Y, uv, rho):
        self.Y.append(Y)
        self.s.append(uv)
        self.rho.append(rho)
        self.margin.append(self.model.margin(uv))
        self.occ.append(self.model.occlusion(uv))

    def result(self, status: str, message: str, escapes: int, t0: float, **fields) -> Plan:
        return Plan(status, message, np.array(self.Y), np.array(self.s), np.array(self.rho),
                    np.array(self.margin), np.array(self.occ).reshape(len(self.Y), -1),
                    escapes, time.perf_counter() - t0,
                    guarded_pairs=tuple(self.model.task.guarded_pairs), **fields)


def plan_path(recon: Reconstruction, K, params: PlannerParams,
              task: ConstraintParams) -> Plan:
    """Plan the camera path from the initial configuration Y_i to Y = 0 (eqs. 1, 7).

    Args:
        recon: the scaled Euclidean reconstruction between the desired and initial
            images (gives Y_i and the image prediction of eqs. 13-16).
        K: (3, 3) intrinsics A.
        params: the potential field's parameters (e.g. the scenario's planner section).
        task: the path constraints of the task (:class:`.constraint_params.ConstraintParams`),
            of which the planner uses the image size, the guarded pairs and the parts'
            marks, ``relax_tolerance_px`` (module docstring) and which constraints are
            active: the visibility potential is used when "border" is, the occlusion
            potential when "occlusion" is. Their walls stand at its border_margin_px and
            xi_px (relaxed near the start and goal as its check relaxes them: module
            docstring); its xi_px must be params'.

    Returns:
        a Plan; a plan that fails is not an exception, its status says why.
    Raises ValueError on invalid K or guarded pairs, an alpha_px not above the border
    margin, or an xi_px that is not the task's.
    """
    t0 = time.perf_counter()
    p = params
    model = _Model(recon, K, p, task)
    path = _Path(model)
    Y = Y_of(recon)
    uv, rho = model.predict(Y)
    path.append(Y, uv, rho)

    problem = model.relax(uv, model.predict(np.zeros(6))[0])
    if problem:
        status = ("unreachable" if "desired" in problem else
                  "occluded" if "hull" in problem else "fov_exit")
        return path.result(status, problem, 0, t0)

    norm_Y_i = max(_norm(Y), p.eps)
    state = _State(0, Y, uv, rho)
    # Steps whose dense check is deferred, checked DEFERRED_CHECKS at a time (or before the
    # plan ends): (the state before the step, its segment). A step that fails it is taken
    # again from there, with its check: the same path as checking every step at once.
    pending, batch, retake = [], DEFERRED_CHECKS, -1
    while True:
        after, segment, end = _step(model, path, state, norm_Y_i, defer=state.k != retake)
        if segment is not None:
            pending.append((state, segment))
        if pending and (end is not None or len(pending) >= batch):
            Y_a, Y_b = (np.array(ends) for ends in zip(*(seg for _, seg in pending)))
            ok = model.constraints.segments_ok(Y_a, Y_b)
            if not ok.all():
                after = pending[int(np.argmin(ok))][0]
                path.truncate(after.k + 1)
                end, retake, batch = None, after.k, 1
            else:
                batch = min(2 * batch, DEFERRED_CHECKS)
            pending.clear()
        if end is not None:
            return path.result(*end, t0)
        state = after


def _step(model: _Model, path: _Path, s: _State, norm_Y_i: float, defer: bool):
    """Step k = s.k of eq. 1 from the state s, its configuration appended to the path:
    (the state after it, its segment (Y_k, Y_k+1) when its dense check was deferred (else
    None), (status, message, escapes) when the plan ends here (else None))."""
    p, k, Y = model.p, s.k, s.Y
    if k >= p.max_steps:
        return s, None, ("timeout", f"no convergence within {p.max_steps} steps", s.escapes)
    if _norm(Y) <= p.eps * (1.0 + 1e-9):  # (a grown step may land on eps)
        path.append(np.zeros(6), *model.predict(np.zeros(6)))
        return s, None, ("converged", f"reached the goal in {k + 1} steps", s.escapes)
    F = model.force(Y, s.uv, s.rho, s.gain)
    eps_k = model.step_length(Y, F, s.previous)
    Y_next, uv, rho, deferred = model.safe_step(Y, s.uv, eps_k * F / _norm(F), defer)
    if Y_next is None:
        return s, None, ("local_minimum", f"step {k}: every step crosses a barrier ({uv})",
                         s.escapes)
    segment = (Y, Y_next) if deferred else None
    path.append(Y_next, uv, rho)
    if _norm(Y_next) > p.divergence_factor * norm_Y_i:
        why = f"step {k}: |Y| grew beyond {p.divergence_factor} |Y_i|"
        return s, segment, ("diverged", why, s.escapes)
    escape_left = max(s.escape_left - 1, 0)
    gain = s.gain if escape_left else 1.0
    escapes, last_stall_check = s.escapes, s.last_stall_check
    if k + 1 - last_stall_check >= p.stall.window_steps and _stalled(path.Y, p.stall):
        if escapes >= p.escape.max_attempts:
            why = f"step {k}: stalled at |Y| = {_norm(Y_next):.3f} after {escapes} escapes"
            return s, segment, ("local_minimum", why, escapes)
        escapes += 1
        gain, escape_left, last_stall_check = p.escape.gain_factor, p.escape.steps, k + 1
    return (_State(k + 1, Y_next, uv, rho, (F, eps_k), gain, escape_left, escapes,
                   last_stall_check), segment, None)


def _norm(v) -> float:
    """|v| of a vector v (n,): np.linalg.norm's value (the square root of v . v), without
    its overhead (the planner takes several at every step)."""
    return math.sqrt(v.dot(v))


def _least_squares(A, b) -> np.ndarray:
    """A^+ b for a full-column-rank A (2n, 6) by the normal equations (a 6 x 6 solve, several
    times cheaper than an SVD); the pseudo-inverse when A^T A is singular or ill-conditioned."""
    AtA = A.T @ A
    try:
        diag = np.diag(np.linalg.cholesky(AtA))  # its squared ratio bounds the conditioning
        if diag.min() > 1e-5 * diag.max():
            return np.linalg.solve(AtA, A.T @ b)
    except np.linalg.LinAlgError:  # not positive definite: rank-deficient
        pass
    return np.linalg.pinv(A) @ b


def _stalled(Ys: list, stall: StallTest) -> bool:
    """Net displacement over the last stall.window_steps steps below stall.fraction times
    the path length over them (:class:`StallTest`)."""
    if len(Ys) <= stall.window_steps:
        return False
    recent = np.array(Ys[-1 - stall.window_steps:])
    length = np.linalg.norm(np.diff(recent, axis=0), axis=1).sum()
    return _norm(recent[-1] - recent[0]) < stall.fraction * length


def plan_through(recon: Reconstruction, K, params: PlannerParams, task: ConstraintParams, Y,
                 message: str, t0: float) -> Plan:
    """A converged Plan along the given path Y (N, 6) (e.g. the global stage's): the
    predicted images, depth ratios, margins and occlusion distances at every Y_k.
    params, task: as for :func:`plan_path`. t0: the perf_counter() time the planning
    started (for time_s)."""
    path = _Path(_Model(recon, K, params, task))
    for Y_k in np.asarray(Y, dtype=float):
        path.append(Y_k, *path.model.predict(Y_k))
    return path.result("converged", message, 0, t0)
