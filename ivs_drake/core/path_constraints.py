"""The constraints every planned camera path must meet, judged from the reconstruction alone.

A configuration Y = [t; theta*u] (t = p_DC / d*, theta*u of R_DC; paper sec. 3.2) is
judged on the image predicted there by eqs. 13-16 (:func:`~.prediction.predict_unchecked`),
never on the true poses or depths. The constraints (docs/method.md, "Constraints"):

- ``border``: every mark at least ``border_margin_px`` inside the image (the set C of
  sec. 3.5.1 with a hard margin);
- ``occlusion``: every guarded mark j at least xi (the paper's d_min) from the hull of its
  part P (sec. 3.5.2, eqs. 21-22);
- ``depth``: every predicted depth ratio rho_j = Z_j / d* at least ``min_depth_ratio``;
- ``facing``: every mark of a part seen from the part's front, at most
  ``max_view_angle_rad`` from its plane's normal. The part's plane comes from the
  reconstruction: X_j / d* = rho*_j m*_j in D (eq. 16), a plane fitted per part, its normal
  oriented toward the desired camera. A disk seen edge-on is no blob the extractor keeps.

Which constraints are active follows the planner's potentials (``none``: depth only, as
the paper's Fig. 5; ``visibility``: border and depth, Fig. 6; ``both``: all).

Start and goal. The camera starts where it is and the goal is where the user taught it:
a constraint the start (goal) image violates is relaxed near the start (goal) only. Its
threshold there is the start's (goal's) value less ``relax_tolerance_px`` (or
``relax_tolerance_rad``) and rises linearly back to the nominal one over the distance
``relax_distance`` (Y units, d*-scaled metres plus radians of the rotation between the
two configurations, whichever form of theta*u either uses).

Between configurations a path is checked densely: samples are inserted until no mark moves
more than ``check_step_px`` between two consecutive ones (:meth:`PathConstraints.densify`).

Reach. A search may also be given the robot's own test of which configurations it can reach
(``reachable``; in a Drake run the arm's reach, limits, collisions and lines of sight,
:mod:`ivs_drake.drake.workcell_check`, docs/method.md sec. 10.3): :meth:`PathConstraints.feasible`,
and so every configuration and segment the global stage keeps, then meets it too. It is no
image constraint: :meth:`PathConstraints.check_path` does not judge it (the arm's joint-path
check judges the path).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .camera import check_intrinsic_matrix
from .constraint_params import (  # noqa: F401 (re-exported: the constraints' data)
    ACTIVE_BY_POTENTIALS,
    CONSTRAINTS,
    ConstraintParams,
    PathCheck,
)
from .densify import MAX_SAMPLES, MAX_SPLITS, densify  # noqa: F401 (re-exported)
from .guarded_pairs import auto_guarded_pairs, part_planes  # noqa: F401 (re-exported)
from .path_batches import robot_test, starts_among
from .polygon import signed_distances_batch
from .potentials import border_margins
from .prediction import predict_unchecked, prediction_m_star
from .rotation import rotation_angle_between, rotation_from_thetau_unchecked
from .violations import Violation, describe, worst_violation


class _Prediction(NamedTuple):
    """The image predicted at N configurations (eqs. 13-16), what every constraint is
    computed from: uv (N, n, 2) pixels (NaN for a mark behind the camera), rho (N, n),
    R (N, 3, 3) the rotations R_DC, P (N, n, 3) the marks' scaled directions in C,
    behind (N, n) bool (rho <= 0)."""

    uv: np.ndarray
    rho: np.ndarray
    R: np.ndarray
    P: np.ndarray
    behind: np.ndarray

    @classmethod
    def of(cls, raw) -> _Prediction:
        """From predict_unchecked's (uv, rho, R, P)."""
        uv, rho, R, P = raw
        behind = rho <= 0
        return cls(np.where(behind[..., None], np.nan, uv), rho, R, P, behind)

    def rows(self, rows: np.ndarray) -> _Prediction:
        """The prediction at the configurations ``rows`` only."""
        return _Prediction(*(a[rows] for a in self))


#: The order :meth:`PathConstraints.feasible` tests the constraints in: the cheap ones
#: first, so that the costly occlusion distances are computed only where the others hold.
_CHEAP_FIRST = ("depth", "border", "facing", "occlusion")
#: How much a pixel constraint's value moves at most per pixel a mark moves
#: (:meth:`PathConstraints.clear_ends`).
_LIPSCHITZ = {"border": 1.0, "occlusion": 2.0}


class PathConstraints:
    """The constraints of one planning problem: reconstruction, intrinsics, start Y_s.

    Args:
        recon: the scaled reconstruction (its uv_star, n_star, kappa, rho_star).
        K: (3, 3) intrinsics A. params: ConstraintParams. Y_start: (6,) the start.
        reachable: optional callable(Y (N, 6)) -> (N,) bool, the configurations the robot
            can reach, Y's rows a path in order (module docstring, "Reach"); None: every one.
            One with a parameter ``starts`` is asked several paths at once
            (:func:`.path_batches.robot_test`).
    """

    def __init__(self, recon, K, params: ConstraintParams, Y_start, reachable=None):
        self.p, self.K = params, check_intrinsic_matrix(K)
        self.reachable = None if reachable is None else robot_test(reachable)
        self.m_star_h = prediction_m_star(recon, self.K)
        self.n_star, self.kappa, self.rho_star = recon.n_star, recon.kappa, recon.rho_star
        self.n_marks = len(self.kappa)
        self.pairs = [(int(j), int(p)) for j, p in params.guarded_pairs]
        self._pair_groups = []  # per guarded part: (pair rows, guarded marks, part's marks)
        for p, marks in enumerate(params.part_points):
            rows = [k for k, (_, part) in enumerate(self.pairs) if part == p]
            if rows:
                self._pair_groups.append((rows, [self.pairs[k][0] for k in rows], list(marks)))
        normals, _, has_plane = part_planes(recon, self.K, params.part_points)
        owner = np.full(self.n_marks, -1)
        for p, marks in enumerate(params.part_points):
            owner[list(marks)] = p
        self.faced = np.flatnonzero((owner >= 0) & has_plane[np.maximum(owner, 0)])
        self.mark_normals = normals[owner[self.faced]] if len(self.faced) else np.zeros((0, 3))
        self.Y_start = np.asarray(Y_start, dtype=float)
        self.R_start = rotation_from_thetau_unchecked(self.Y_start[3:])
        self.nominal = {"border": params.border_margin_px, "occlusion": params.xi_px,
                        "depth": params.min_depth_ratio, "facing": params.max_view_angle_rad}
        self._start = self.values(self.Y_start[None])
        self._goal = self.values(np.zeros((1, 6)))
        self._thresholds = {name: self._threshold_ends(name) for name in CONSTRAINTS}
        self._unrelaxed = {name: all(np.all(relaxed == ends[1]) for relaxed in ends[2])
                           for name, ends in self._thresholds.items()}
        self._check_order = sorted(params.active, key=_CHEAP_FIRST.index)

    def target_points(self) -> np.ndarray:
        """The reconstructed marks X_j / d* = rho*_j m*_j (n, 3), in D (eqs. 15-16)."""
        return self.rho_star[:, None] * self.m_star_h

    def target_centroid(self) -> np.ndarray:
        """The centroid (3,) of the reconstructed marks X_j / d* = rho*_j m*_j, in D."""
        return self.target_points().mean(axis=0)

    # --- raw values -----------------------------------------------------------------
    def values(self, Y) -> dict:
        """Per constraint, the raw values at the configurations Y (N, 6):

        border (N, n) each mark's distance to the nearest border (px); occlusion (N, p)
        each guarded pair's signed distance (px); depth (N, n) rho; facing (N, f) the view
        angle (rad) of each mark of a part with a plane. A mark behind the camera gets
        border -inf and facing pi.
        """
        return self._evaluate(Y)[0]

    def _evaluate(self, Y, prediction: _Prediction | None = None) -> tuple[dict, np.ndarray]:
        """(:meth:`values`, R_DC (N, 3, 3)) at Y (N, 6) (``prediction``: Y's, if known)."""
        pred = self._predict(Y) if prediction is None else prediction
        names = ("border", "depth", "occlusion", "facing")
        return {name: self._value(name, pred) for name in names}, pred.R

    def _predict(self, Y) -> _Prediction:
        return _Prediction.of(self._predict_raw(np.atleast_2d(Y)))

    def _predict_raw(self, Y):
        return predict_unchecked(Y, self.m_star_h, self.n_star, self.kappa, self.rho_star,
                                 self.K)

    def _value(self, name: str, pred: _Prediction) -> np.ndarray:
        """The raw values (N, elements) of the constraint ``name`` (see :meth:`values`),
        row by row: the rows of a prediction give the rows of its values."""
        uv, behind = pred.uv, pred.behind
        if name == "border":  # the visibility potential's distance (one definition)
            border = border_margins(uv, self.p.width_px, self.p.height_px)
            return np.where(behind, -np.inf, border)
        if name == "depth":
            return pred.rho
        if name == "occlusion":
            occ = np.zeros((len(uv), len(self.pairs)))
            for rows, guarded, marks in self._pair_groups:
                occ[:, rows] = signed_distances_batch(uv[:, guarded], uv[:, marks])
            occ[behind.any(axis=1)] = -np.inf
            return occ
        if not len(self.faced):
            return np.zeros((len(uv), 0))
        n_C = self.mark_normals @ pred.R                                 # (R_DC^T n_P)^T
        sight = -pred.P[:, self.faced]                                   # mark -> camera, in C
        sight = sight / np.linalg.norm(sight, axis=-1, keepdims=True)
        cos = (n_C * sight).sum(axis=-1)
        return np.where(behind[:, self.faced], np.pi, np.arccos(np.clip(cos, -1.0, 1.0)))

    # --- thresholds and slack -------------------------------------------------------
    def _ramps(self, Y, R) -> tuple[np.ndarray, np.ndarray]:
        """(w_start, w_goal) (N,) in [0, 1]: 0 at the start (goal), 1 from relax_distance on;
        R: the rotations R_DC (N, 3, 3) of Y."""
        to_start = np.linalg.norm(Y[:, :3] - self.Y_start[:3], axis=1) + \
            rotation_angle_between(R, self.R_start)
        to_goal = np.linalg.norm(Y[:, :3], axis=1) + rotation_angle_between(R, np.eye(3))
        d = self.p.relax_distance
        return np.clip(to_start / d, 0.0, 1.0), np.clip(to_goal / d, 0.0, 1.0)

    def slack(self, Y, names=None) -> dict:
        """Per constraint of ``names`` (default: the active ones), the slack (N, elements) at
        Y (N, 6): > 0 where met. A constraint with no element (no guarded pair, no plane)
        is left out."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        return self._slack(Y, *self._evaluate(Y), names)

    def _slack(self, Y, values, R, names=None) -> dict:
        """:meth:`slack` from the raw values and rotations :meth:`_evaluate` gave at Y."""
        w_s, w_g = self._ramps(Y, R)
        return {name: self._slack_of(name, values[name], w_s, w_g)
                for name in (self.p.active if names is None else names)
                if values[name].shape[1]}

    def _threshold_ends(self, name: str) -> tuple:
        """(sign, h, (relaxed_start, relaxed_goal), low, low_finite) of the constraint
        ``name``: sign -1 for facing (an upper bound on the angle) else 1, h the signed
        nominal threshold, the signed thresholds (elements,) it is relaxed to at the start
        and at the goal, their minimum (elements,) and where it is finite."""
        sign = -1.0 if name == "facing" else 1.0
        tol = (self.p.relax_tolerance_rad if name == "facing" else
               0.5 * self.p.min_depth_ratio if name == "depth"
               else self.p.relax_tolerance_px)
        h = sign * self.nominal[name]
        relaxed = tuple(np.minimum(h, sign * ends[name][0] - tol)
                        for ends in (self._start, self._goal))
        low = np.minimum(*relaxed)
        return sign, h, relaxed, low, np.isfinite(low)

    def _signed_threshold(self, name: str, w_s, w_g) -> np.ndarray:
        """The signed threshold (N, elements) of the constraint ``name`` at configurations
        of ramps (w_s, w_g) (N,) (:meth:`_ramps`): min(h, r + (h - r) w) over the start's
        and the goal's relaxed r."""
        _, h, relaxed_ends, _, _ = self._thresholds[name]
        threshold = np.full((len(w_s), np.size(relaxed_ends[0])), h)
        for relaxed, w in zip(relaxed_ends, (w_s, w_g)):
            threshold = np.minimum(threshold, relaxed + (h - relaxed) * w[:, None])
        return threshold

    def _slack_of(self, name: str, v, w_s, w_g) -> np.ndarray:
        """The slack (N, elements) of the constraint ``name`` from its raw values v and the
        ramps (w_s, w_g) (N,) of :meth:`_ramps` at the same configurations: sign v minus
        the signed threshold (:meth:`_signed_threshold`)."""
        return self._thresholds[name][0] * v - self._signed_threshold(name, w_s, w_g)

    def thresholds(self, Y, name: str) -> np.ndarray:
        """The threshold (N, elements) of the constraint ``name`` at the configurations Y
        (N, 6), in its value's unit: the nominal one, relaxed near the start and the goal
        (module docstring). The slack of :meth:`slack` is the value less it (the angle
        less it, negated, for facing). Stage one's barriers stand here
        (:mod:`.planner`): one definition of each margin for the potential and the check."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        sign, h, relaxed_ends, _, _ = self._thresholds[name]
        if self._unrelaxed[name]:  # nothing relaxed
            return np.full((len(Y), np.size(relaxed_ends[0])), sign * h)
        R = rotation_from_thetau_unchecked(Y[:, 3:])
        return sign * self._signed_threshold(name, *self._ramps(Y, R))

    def _decided(self, name: str, v) -> tuple[np.ndarray, np.ndarray]:
        """(met, open) (N,) bool from the raw values v (N, elements) alone, without the
        ramps: the threshold of :meth:`_slack_of` lies in [min(r_start, r_goal), h] (w in
        [0, 1], rounding monotone), so a row whose every element beats h is met, one with an
        element not beating the lowest is not, and only the others (open) need the ramps.
        Elements with a non-finite relaxed threshold are always open."""
        sign, h, _, low, low_finite = self._thresholds[name]
        signed = sign * v
        met = ((signed - h > 0) & low_finite).all(axis=1)
        failed = (signed - low <= 0).any(axis=1)
        return met, ~met & ~failed

    def feasible(self, Y, robot: bool = True, alone: bool = False) -> np.ndarray:
        """(N,) bool: every active constraint met at each configuration of Y (N, 6), each
        reachable (a ``reachable`` test given and ``robot``); ``alone``: Y's rows no path."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        return self._feasible(Y, self._predict(Y), robot=robot, alone=alone)

    def robot_ok(self, Y, starts=None) -> np.ndarray:
        """(N,) bool: the ``reachable`` test alone at Y (N, 6) (all True without one); the
        rows a path in order, or several paths (``starts``: the first row of each)."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        if self.reachable is None:
            return np.ones(len(Y), dtype=bool)
        return np.asarray(self.reachable(Y, starts), dtype=bool)

    def _feasible(self, Y, pred: _Prediction, every: bool = False, robot: bool = True,
                  alone: bool = False) -> np.ndarray:
        """:meth:`feasible` at Y (N, 6) from its prediction: the constraints in the order
        _CHEAP_FIRST, each only at the configurations that met the ones before, the ramps
        only where the values alone do not decide (:meth:`_decided`): the same answer, row
        by row. ``every``: stop at the first constraint some configuration fails, when only
        ``.all()`` of the answer is wanted (the rows then are not all decided)."""
        ramps = None
        ok = np.ones(len(Y), dtype=bool)
        for name in self._check_order:
            rows = None if ok.all() else np.flatnonzero(ok)
            if rows is not None and not len(rows):
                break
            v = self._value(name, pred if rows is None else pred.rows(rows))
            if not v.shape[1]:
                continue
            met, undecided = self._decided(name, v)
            if undecided.any():
                ramps = self._ramps(Y, pred.R) if ramps is None else ramps
                at = np.flatnonzero(undecided) if rows is None else rows[undecided]
                met[undecided] = (self._slack_of(name, v[undecided], ramps[0][at],
                                                 ramps[1][at]) > 0).all(axis=1)
            if every and not met.all():
                ok[:] = False
                break
            if rows is None:
                ok &= met
            else:
                ok[rows] = met
        if robot and ok.any():
            rows = np.flatnonzero(ok)
            ok[rows] = self.robot_ok(Y[rows], np.arange(len(rows)) if alone else None)
        return ok

    # --- paths ----------------------------------------------------------------------
    def densify(self, Y, max_rounds: int = 6) -> np.ndarray:
        """Y (N, 6) with samples inserted on the straight segments (in Y) between
        configurations until no mark moves more than check_step_px between two samples."""
        return self._densify(Y, max_rounds)[0]

    def _densify(self, Y, max_rounds: int = 6) -> tuple[np.ndarray, _Prediction]:
        """(:meth:`densify`, its prediction) (:func:`.densify.densify`, at check_step_px)."""
        dense, raw, _ = densify(Y, self._predict_raw, self.p.check_step_px,
                                max_rounds=max_rounds)
        return dense, _Prediction.of(raw)

    def segment_ok(self, Y_a, Y_b) -> bool:
        """Whether the straight segment Y_a -> Y_b (in Y) meets every active constraint."""
        dense, pred = self._densify(np.array([Y_a, Y_b]))
        return bool(self._feasible(dense, pred, every=True).all())

    def segments_ok(self, Y_a, Y_b) -> np.ndarray:
        """(M,) bool: :meth:`segment_ok` of each segment Y_a[m] -> Y_b[m] (Y_a, Y_b: (M, 6)),
        the M segments densified and judged in one batch: the same answers."""
        Y = np.stack([np.atleast_2d(Y_a), np.atleast_2d(Y_b)], axis=1).reshape(-1, 6)
        if not len(Y):
            return np.zeros(0, dtype=bool)
        dense, raw, starts = densify(Y, self._predict_raw, self.p.check_step_px,
                                     starts=np.arange(0, len(Y), 2))
        ok = self._feasible(dense, _Prediction.of(raw), robot=False)
        ok = np.logical_and.reduceat(ok, starts)
        if self.reachable is not None and ok.any():  # on each segment's own samples
            bounds = np.append(starts, len(dense))
            rows = np.concatenate([np.arange(*bounds[m:m + 2]) for m in np.flatnonzero(ok)])
            firsts = starts_among(rows, starts)
            ok[ok] = np.logical_and.reduceat(self.robot_ok(dense[rows], firsts), firsts)
        return ok

    def clear_ends(self, values: dict, jump_px: float) -> bool:
        """Whether a segment meets the active constraints with room to spare, judged from its
        two ends alone, so that its dense samples (:meth:`segment_ok`) need not be checked.
        values: per active constraint, its raw values (2, elements) at the two ends (as
        :meth:`values`); jump_px: the largest move of a mark between them. True only when
        every active constraint is a pixel one (border, occlusion: stage one's barriers) and
        at both ends every value beats its nominal threshold (no relaxed one exceeds it) by
        L jump_px + check_step_px, L = 1 for the border (a mark's distance to a border moves
        at most as much as the mark), 2 for occlusion (a mark and its part's hull move).
        Halfway, a mark is about jump_px / 2 from either end (the value within L jump_px / 2
        of both ends'): a factor 2 to spare for a curved image path."""
        if not set(self.p.active) <= set(_LIPSCHITZ) or not np.isfinite(jump_px):
            return False
        for name in self.p.active:
            _, h, _, _, low_finite = self._thresholds[name]
            room = _LIPSCHITZ[name] * jump_px + self.p.check_step_px
            if not (low_finite.all() and (np.asarray(values[name]) - h > room).all()):
                return False
        return True

    def check_path(self, Y) -> PathCheck:
        """Judge the path Y (N, 6) densely on every constraint (see the module docstring):
        PathCheck.ok and .violation speak of the active ones, .violations of all."""
        dense, pred = self._densify(Y)
        values, R = self._evaluate(dense, pred)
        slack = self._slack(dense, values, R, CONSTRAINTS)
        margins, smallest = dict.fromkeys(CONSTRAINTS), dict.fromkeys(CONSTRAINTS)
        worst = dict.fromkeys(CONSTRAINTS)
        for name, s in slack.items():
            margins[name] = float(s.min())
            v = values[name]
            smallest[name] = float(v.max() if name == "facing" else v.min())
            worst[name] = worst_violation(name, v, s, *self._elements(name))
        violations = {name: "" if w is None else self._describe(w) for name, w in worst.items()}
        active = [name for name in self.p.active if worst[name] is not None]
        violated = min(active, key=lambda name: worst[name].first) if active else ""
        for name in set(CONSTRAINTS) - set(self.p.active):
            margins[name] = None  # reported as not enforced
        return PathCheck(not violated, margins, smallest, violations[violated] if violated
                         else "", len(dense), violations, worst, violated)

    def _elements(self, name: str) -> tuple:
        """(marks, parts) of the elements (columns) of the constraint ``name``'s values:
        the mark of each, and the part of each guarded pair (occlusion; else None)."""
        if name == "occlusion":
            return [j for j, _ in self.pairs], [p for _, p in self.pairs]
        return (self.faced if name == "facing" else np.arange(self.n_marks)), None

    def _describe(self, violation: Violation) -> str:
        return describe(violation, self.p.mark_names, self.p.part_names)
