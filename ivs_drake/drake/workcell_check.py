"""What the robot knows of its cell, as the planner asks it: reach, limits, collisions, sight.

The plan lives in Y = [t; theta*u] with t = p_DC / d* (docs/method.md sec. 9), so a
configuration has a camera pose in W only once a d* is chosen; the robot knows d* only
roughly (d_star_estimate_m, robot.d_star_uncertainty). :class:`WorkcellCheck` judges a
configuration as the arm would meet it:

- at the planning d* (:meth:`WorkcellCheck.placement`: the d* the arm measures, then the
  estimate and the scales of the joint-path check's range, the first that places the start
  and the goal in reach): the arm's closed-form inverse kinematics on the branch of its
  joints at the start (:mod:`.analytic_ik`), the joint limits
  (robot.joint_limit_margin_rad), the elbow's bend (robot.min_elbow_bend_rad), and no
  collision (Drake's SceneGraphCollisionChecker on the robot's own model: the arm, its
  camera and the workcell, padded by workcell.planning_clearance_m; never the target's
  geometry);
- at every d* of the window the arm's measured displacement leaves
  (:meth:`WorkcellCheck.d_star_window`: d*_arm within workcell.d_star_tolerance; without
  a measurement, the joint-path check's scales) that the images and the arm do not rule
  out: no line of sight from the camera to a mark crossing an obstacle (grown by
  workcell.sight_margin_m), the marks placed by the reconstruction (X_j = d* rho*_j m*_j in
  D, eqs. 15-16). The table is not in the lines of sight: it carries the target, and a
  camera below its top collides with it first.

A d* is ruled out when, placed at it, the start or the goal would put the arm in collision
or hide a mark behind the workcell: the arm is at the start, and was taught at the goal,
and both images show every mark, so at the true d* neither can happen. With no workcell
only the reach, the limits, the elbow and the arm's own links are checked (docs/workcell.md).
"""

from __future__ import annotations

import numpy as np
from pydrake.planning import RobotCollisionType

from ..core.obstacles import first_hit
from ..core.path_batches import by_neighbours, starts_among, thinned
from ..core.rotation import rotation_from_thetau_unchecked
from ..core.ur_ik import wrap_angle
from ..scenario import Scenario
from .analytic_ik import AnalyticIK
from .arm import ArmKinematics
from .collision_model import collision_checker
from .joint_path_check import d_star_scales

#: The smallest |t| = |p_DC| / d* from which the arm's displacement measures d*
#: (:meth:`WorkcellCheck.d_star_window`): a smaller motion measures it too poorly.
MIN_T_FOR_D_STAR = 0.05
#: The spacing (m) of the configurations the search's test judges along a densely sampled
#: segment, a rotation counted as its angle times LEVER_ARM_M (the arm's links move about
#: that far from the camera): :meth:`WorkcellCheck.configurations_ok`.
SAMPLE_SPACING_M, LEVER_ARM_M = 0.003, 0.5
#: The spacing (m, counted as SAMPLE_SPACING_M is) of the configurations whose collisions
#: the search's test asks Drake: the padding (workcell.planning_clearance_m, 2 cm by
#: default) is twice it, and the found path's every joint-space edge is checked again
#: (:meth:`WorkcellCheck.path_verdict`).
COLLISION_SPACING_M = 0.01
#: How far (m) :meth:`WorkcellCheck.clearance_along` looks for the nearest geometry.
INFLUENCE_M = 0.5
#: Where the start or the goal is nearer the cell (or the arm to itself) than the planning
#: clearance, the collision padding is their distance less this (m): the plan then keeps
#: at least that (:meth:`WorkcellCheck.placement`), as the image constraints are relaxed
#: at the ends.
END_SLACK_M = 0.002


class WorkcellCheck:
    """The configuration test and the path test of the module docstring for one task.

    Args:
        scenario: the robot, the workcell and the d* estimate.
        kin: the arm's kinematics; q_initial (6,): its joints at the start, X_WC_initial
            (4, 4) the camera there (the branch and the anchor of every placement).
        recon_marks_D: (n, 3) the reconstructed marks X_j / d* = rho*_j m*_j in D.
        p_DC_measured_m: optional (3,) the camera's displacement the arm measures between the
            taught and the first joint readings (m, in D): with the reconstruction's t it
            measures d* (:meth:`d_star_window`).
        checker: the collision checker (:func:`collision_checker`; made here if None).
    """

    def __init__(self, scenario: Scenario, kin: ArmKinematics, q_initial, X_WC_initial,
                 recon_marks_D, p_DC_measured_m=None, checker=None):
        robot, cell = scenario.robot, scenario.workcell
        self.ik = AnalyticIK(kin)
        self.q_ref = np.asarray(q_initial, dtype=float)
        self.X_WC_initial = np.asarray(X_WC_initial, dtype=float)
        self.marks_D = np.asarray(recon_marks_D, dtype=float)
        self.margin_rad = robot.joint_limit_margin_rad
        self.min_bend_rad = robot.min_elbow_bend_rad
        self.clearance_m = cell.planning_clearance_m
        self.checker = checker or collision_checker(scenario, self.clearance_m)
        self.sight = [o.primitive() for o in cell.obstacles]  # lines of sight: not the table
        self.sight_margin_m = cell.sight_margin_m
        self.names = [f"obstacle {o.name}" for o in cell.obstacles]
        self.mark_ids = scenario.mark_ids()
        self.has_cell = not cell.empty
        factors = sorted(d_star_scales(*robot.d_star_uncertainty),
                         key=lambda f: (abs(np.log(f)), f))  # the estimate first, then nearest
        self.scales = [f * scenario.d_star_estimate_m for f in factors]
        self.d_star_range_m = (robot.d_star_uncertainty[0] * scenario.d_star_estimate_m,
                               robot.d_star_uncertainty[1] * scenario.d_star_estimate_m)
        self.tolerance = cell.d_star_tolerance
        self.p_DC_measured_m = None if p_DC_measured_m is None else np.asarray(
            p_DC_measured_m, dtype=float)
        self._ends = {}  # Y_start's bytes -> (planning d*, bend, {d* not ruled out: margins})
        self._padding = {}  # Y_start's bytes -> the collision padding (m) of its plan
        self._padding_in_use = None  # set now: a shared checker may hold another's
        self._use_padding((self.clearance_m, self.clearance_m))

    # --- placements ---------------------------------------------------------------------
    def _placed(self, Y, Y_start, d_star_m, R_DC=None):
        """(X_WC (N, 4, 4), p_WM (n, 3)): the configurations Y (N, 6) and the marks placed
        with the distance d_star_m, the camera at X_WC_initial at Y_start (X_WC =
        X_WD X_DC, X_WD = X_WC_initial X_DC(Y_start)^-1; docs/method.md sec. 9). R_DC
        (N, 3, 3): Y's rotations, when the caller has them (they do not depend on d*)."""
        Y = np.atleast_2d(Y)
        R_DC = rotation_from_thetau_unchecked(Y[:, 3:]) if R_DC is None else R_DC
        R_WD = self.X_WC_initial[:3, :3] @ rotation_from_thetau_unchecked(Y_start[3:]).T
        p_WD = self.X_WC_initial[:3, 3] - R_WD @ (d_star_m * np.asarray(Y_start[:3]))
        X_WC = np.zeros((len(Y), 4, 4))
        X_WC[:, :3, :3] = R_WD @ R_DC
        X_WC[:, :3, 3] = (d_star_m * Y[:, :3]) @ R_WD.T + p_WD
        X_WC[:, 3, 3] = 1.0
        return X_WC, (d_star_m * self.marks_D) @ R_WD.T + p_WD

    def d_star_window(self, Y_start) -> list[float]:
        """The d* (m) the lines of sight are checked at, for a start Y_start (6,): the scales
        of the joint-path check's range (the estimate first, then by ratio from it); or,
        when the arm measured the displacement p_DC and the reconstruction's t = p_DC / d*
        is not small (|t| >= MIN_T_FOR_D_STAR), the window d*_arm (1 - tol), d*_arm,
        d*_arm (1 + tol) around the arm's d*_arm = |p_DC| / |t| (tol:
        workcell.d_star_tolerance: the arm's kinematic and camera-mount errors), kept
        within the joint-path check's range."""
        t = np.linalg.norm(np.asarray(Y_start, dtype=float)[:3])
        if self.p_DC_measured_m is None or t < MIN_T_FOR_D_STAR:
            return list(self.scales)
        d_arm = float(np.linalg.norm(self.p_DC_measured_m)) / t
        low, high = self.d_star_range_m
        window = [d_arm, d_arm * (1 - self.tolerance), d_arm * (1 + self.tolerance)]
        return [d for d in window if low <= d <= high] or list(self.scales)

    def placement(self, Y_start) -> tuple[float | None, float, dict]:
        """(planning d*, elbow bend, {consistent d*: sight margins}) for a start Y_start (6,),
        in m and rad.

        The planning d* is the first of the arm's d* (:meth:`d_star_window`) and the
        range (the estimate, then by ratio from it) that places the start and the goal
        within the arm's reach and limits, more than END_SLACK_M from the cell and from
        itself; None when none does (the reach and the limits then go unchecked: the
        joint-path check judges). The collision padding is the planning clearance, or the
        ends' distance there less END_SLACK_M when less (:meth:`padding_m`: a start beside
        a fixture is not refused, the plan keeps at least what the ends have). The elbow bend is the least the planner keeps: robot.min_elbow_bend_rad,
        or what the start or the goal has when less (relaxed at the ends as the image
        constraints are; near a straight elbow the arm lags the plan). The consistent d* are
        those of the window (:meth:`d_star_window`) at which neither the start nor the goal
        collides or has a mark hidden by the workcell (module docstring); each
        with its sight margins (K, n): workcell.sight_margin_m for each obstacle and mark,
        0 where the start's or the goal's line of sight already passes closer (held only
        to staying clear, as the image constraints are relaxed at the ends)."""
        key = np.asarray(Y_start, dtype=float).tobytes()
        if key not in self._ends:
            ends = np.vstack([Y_start, np.zeros(6)])
            planning, bend, padding = None, 0.0, (self.clearance_m, self.clearance_m)
            window = self.d_star_window(Y_start)
            for d in dict.fromkeys([window[0], *self.scales]):
                q, ok = self.joints(ends, Y_start, d)
                gaps = self._distances(q) if ok.all() else (-np.inf, -np.inf)
                if min(gaps) > END_SLACK_M:
                    planning, bend = d, min(self.min_bend_rad, *np.abs(q[:, 2]))
                    padding = tuple(min(self.clearance_m, gap - END_SLACK_M) for gap in gaps)
                    break
            self._padding[key] = padding
            self._use_padding(padding)
            consistent = {}
            for d in window if self.has_cell else ():
                if self._cell_clear(ends, Y_start, d, 0.0).all():
                    consistent[d] = self._sight_margins(ends, Y_start, d)
            self._ends[key] = (planning, bend, consistent)
        self._use_padding(self._padding[key])
        return self._ends[key]

    def padding_m(self, Y_start) -> tuple[float, float]:
        """The collision paddings (m) the plan from Y_start (6,) keeps, (arm to cell, arm to
        itself): the planning clearance, or less where the start or the goal is nearer
        (:meth:`placement`)."""
        self.placement(Y_start)
        return self._padding[np.asarray(Y_start, dtype=float).tobytes()]

    def _use_padding(self, padding_m: tuple[float, float]) -> None:
        if padding_m != self._padding_in_use:
            self.checker.SetPaddingAllRobotEnvironmentPairs(padding_m[0])
            self.checker.SetPaddingAllRobotRobotPairs(padding_m[1])
            self._padding_in_use = padding_m

    def _distances(self, Q) -> tuple[float, float]:
        """The smallest distances (m) of the arm to the cell and to itself at the joints Q
        (N, 6) (Drake's signed distances; inf when nothing lies within INFLUENCE_M)."""
        nearest = [np.inf, np.inf]
        for q in Q:
            for distance, kind, _, _ in self._clearances(q):
                k = int(kind == RobotCollisionType.kSelfCollision)
                nearest[k] = min(nearest[k], distance)
        return tuple(nearest)

    def _clearances(self, q):
        """[(distance (m), kind, robot body, other body)] of the arm at the joints q (6,)
        within INFLUENCE_M: Drake's distances with the padding in use added back."""
        clearance = self.checker.CalcRobotClearance(q, INFLUENCE_M)
        env, own = self._padding_in_use
        return [(float(distance) + (own if kind == RobotCollisionType.kSelfCollision
                                    else env), kind, robot, other)
                for distance, kind, robot, other in zip(
                    clearance.distances(), clearance.collision_types(),
                    clearance.robot_indices(), clearance.other_indices())]

    def _sight_margins(self, ends, Y_start, d_star_m) -> np.ndarray:
        """(K, n) the sight margins of :meth:`placement` at d_star_m."""
        X_WC, p_WM = self._placed(ends, Y_start, d_star_m)
        margins = np.full((len(self.sight), len(p_WM)), self.sight_margin_m)
        for k, obstacle in enumerate(self.sight):
            close = np.isfinite(obstacle.entry(X_WC[:, None, :3, 3], p_WM[None],
                                               self.sight_margin_m)).any(axis=0)
            margins[k, close] = 0.0
        return margins

    # --- tests --------------------------------------------------------------------------
    def joints(self, Y, Y_start, d_star_m, R_DC=None):
        """(q (N, 6), ok (N,)): the arm's joints on its start branch at the configurations
        Y placed with d_star_m, and whether they exist within the joint limits (R_DC: as
        for :meth:`_placed`)."""
        X_WC, _ = self._placed(Y, Y_start, d_star_m, R_DC)
        return self.ik.solve_branch(X_WC, self.q_ref, limit_margin_rad=self.margin_rad,
                                    checked=False)  # rigid by construction

    def configurations_ok(self, Y, Y_start, starts=None) -> np.ndarray:
        """(N,) bool: the configurations Y (N, 6) the planner may use (module docstring).

        Y's rows are a path in order, or several (``starts``: the first row of each; a
        configuration alone is a path of one row), each judged as if asked alone.
        Consecutive rows of a path closer than SAMPLE_SPACING_M (the camera's move, its
        rotation counted at LEVER_ARM_M) are judged by the nearest rows before and after
        them that are not (both must pass): the planner's dense samples of a segment are a
        fraction of a millimetre apart, far finer than the clearances."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        starts = np.zeros(1, dtype=int) if starts is None else np.asarray(starts, dtype=int)
        keep = self._thinned(Y, SAMPLE_SPACING_M, starts)
        if len(keep) == len(Y):
            return self._configurations_ok(Y, Y_start, starts)
        return by_neighbours(self._configurations_ok(Y[keep], Y_start, starts_among(keep, starts)),
                             keep, len(Y))

    def _thinned(self, Y, spacing_m: float, starts) -> np.ndarray:
        """Indices of the rows of Y (N, 6) kept by :meth:`configurations_ok`: of each path
        (its first row in ``starts``) the first, the last, and each one spacing_m along it
        from the previous kept one (the camera's move, its rotation counted at LEVER_ARM_M)."""
        if len(Y) < 3:
            return np.arange(len(Y))
        d_star = self.scales[0]
        step = (d_star * np.linalg.norm(np.diff(Y[:, :3], axis=0), axis=1)
                + LEVER_ARM_M * np.linalg.norm(np.diff(Y[:, 3:], axis=0), axis=1))
        return thinned(step, spacing_m, starts)

    def _configurations_ok(self, Y, Y_start, starts) -> np.ndarray:
        planning, bend, consistent = self.placement(Y_start)
        R_DC = rotation_from_thetau_unchecked(Y[:, 3:])
        ok = np.ones(len(Y), dtype=bool) if planning is None else \
            self._arm_ok(Y, Y_start, planning, bend, R_DC, starts)
        if consistent and ok.any():
            ok[ok] = self._sight_clear(Y[ok], Y_start, consistent, R_DC[ok])
        return ok

    def _sight_clear(self, Y, Y_start, consistent: dict, R_DC=None) -> np.ndarray:
        """(N,) bool: at every consistent d* (with its margins), no line of sight from the
        configurations Y crosses an obstacle (the search's test; the arm's collisions are
        judged at the planning d* alone, here and in :meth:`path_verdict`). Every d* is
        asked in one batch: (d*, configuration) rows."""
        if not consistent:
            return np.ones(len(Y), dtype=bool)
        R_DC = rotation_from_thetau_unchecked(Y[:, 3:]) if R_DC is None else R_DC
        cameras, marks = zip(*(self._placed(Y, Y_start, d, R_DC) for d in consistent))
        p_WC = np.concatenate([X_WC[:, :3, 3] for X_WC in cameras])          # (S N, 3)
        p_WM = np.repeat(np.stack(marks), len(Y), axis=0)                    # (S N, n, 3)
        margins = np.repeat(np.stack(list(consistent.values()), axis=1), len(Y),
                            axis=1)                                          # (K, S N, n)
        free = self._sight_free(p_WC, p_WM, margins)
        return free.reshape(len(consistent), len(Y)).all(axis=0)

    def _arm_ok(self, Y, Y_start, d_star_m, min_bend_rad: float = 0.0, R_DC=None,
                starts=(0,)) -> np.ndarray:
        """(N,) bool: the arm reaches the configurations Y placed with d_star_m within its
        limits, its elbow bent by at least min_bend_rad (|q3|, 0: straight), collision-free
        (Y's rows in path order, the paths beginning at ``starts``: rows closer than
        COLLISION_SPACING_M are judged by the nearest asked rows of their path before and
        after them). R_DC: as for :meth:`_placed`."""
        q, ok = self.joints(Y, Y_start, d_star_m, R_DC)
        ok &= np.abs(np.nan_to_num(q[:, 2])) >= min_bend_rad
        rows = np.flatnonzero(ok)
        if len(rows):  # collisions asked COLLISION_SPACING_M apart
            keep = self._thinned(Y[rows], COLLISION_SPACING_M, starts_among(rows, starts))
            ok[rows] = by_neighbours(self._collision_free(q[rows[keep]]), keep, len(rows))
        return ok

    def _cell_clear(self, Y, Y_start, d_star_m, margins) -> np.ndarray:
        """(N,) bool: at the configurations Y placed with d_star_m, no line of sight crosses
        an obstacle grown by ``margins`` (a number or (K, n), :meth:`placement`) and, where
        the arm reaches, it collides with nothing."""
        X_WC, p_WM = self._placed(Y, Y_start, d_star_m)
        ok = (self._hidden_by(X_WC, p_WM, margins) < 0).all(axis=1)
        if ok.any():
            q, reach = self.ik.solve_branch(X_WC[ok], self.q_ref,
                                            limit_margin_rad=self.margin_rad)
            free = np.ones(len(q), dtype=bool)
            if reach.any():
                free[reach] = self._collision_free(q[reach])
            ok[ok] = free
        return ok

    def _sight_free(self, p_WC, p_WM, margins) -> np.ndarray:
        """(N,) bool: no line of sight from the camera centres p_WC (N, 3) to their marks
        p_WM (N, n, 3) enters an obstacle grown by its margins ((K, N, n)): as
        ``(_hidden_by(...) < 0).all(axis=1)``, each obstacle asked only of the cameras the
        ones before it left clear."""
        free = np.ones(len(p_WC), dtype=bool)
        for obstacle, margin in zip(self.sight, margins, strict=True):
            rows = np.flatnonzero(free)
            if not len(rows):
                break
            entry = obstacle.entry(p_WC[rows, None], p_WM[rows], margin[rows])
            free[rows] = ~np.isfinite(entry).any(axis=1)
        return free

    def _hidden_by(self, X_WC, p_WM, margins) -> np.ndarray:
        """(N, n) the obstacle each mark p_WM (n, 3) is hidden by from the cameras X_WC
        (N, 4, 4) (grown by ``margins``: a number or (K, n)), -1 where none."""
        margins = margins if np.ndim(margins) == 0 else [m[None] for m in margins]
        return first_hit(self.sight, X_WC[:, None, :3, 3], p_WM[None], margins)

    def _collision_free(self, Q) -> np.ndarray:
        return np.array(self.checker.CheckConfigsCollisionFree(list(Q), parallelize=False),
                        dtype=bool)

    # --- a whole path -------------------------------------------------------------------
    def clearance_along(self, Y, Y_start) -> tuple[float, str, int] | None:
        """(smallest distance (m), 'BODY to BODY', step) of the arm to the workcell or to
        itself along the planned path Y (N, 6) at the planning d* (Drake's signed distances,
        the planning clearance not subtracted); None when the arm is not placed (no planning
        d*) or nothing lies within INFLUENCE_M."""
        planning, _, _ = self.placement(Y_start)
        if planning is None:
            return None
        X_WC, _ = self._placed(Y, Y_start, planning)
        q, ok = self.ik.solve_branch(X_WC, self.q_ref, limit_margin_rad=0.0)
        plant, best = self.checker.plant(), None
        for k in np.flatnonzero(ok):
            for distance, _, robot, other in self._clearances(q[k]):
                if best is None or distance < best[0]:
                    names = (plant.get_body(robot).name(), plant.get_body(other).name())
                    best = (distance, " to ".join(names), int(k))
        return best

    def path_verdict(self, Y, Y_start) -> tuple[str, str] | None:
        """None when the planned path Y (N, 6) clears the cell, else (status, why): a line
        of sight crossing the workcell at a d* not ruled out ("occluded"), or the arm, on
        the joint-space edges between the closed-form joints of consecutive poses, within
        the planning clearance of the cell or of itself ("collision") at the planning d*
        (the clearance absorbs a d* off by a few per cent; docs/workcell.md)."""
        planning, _, consistent = self.placement(Y_start)
        scales = sorted(set(consistent) | ({planning} if planning is not None else set()))
        for d_star_m in scales:
            X_WC, p_WM = self._placed(Y, Y_start, d_star_m)
            if d_star_m in consistent:
                hit = self._hidden_by(X_WC, p_WM, consistent[d_star_m])
                if (hit >= 0).any():
                    k, j = np.argwhere(hit >= 0)[0]
                    return "occluded", (f"mark {self.mark_ids[j]} would be hidden by "
                                        f"{self.names[hit[k, j]]} at step {k} of the plan "
                                        f"(d* {d_star_m:.3g} m)")
            if d_star_m != planning:
                continue
            q, ok = self.ik.solve_branch(X_WC, self.q_ref, limit_margin_rad=self.margin_rad)
            both = ok[:-1] & ok[1:]
            # each edge the short way round (the pointwise joints may differ by a turn)
            edges = [(q[k], q[k] + wrap_angle(q[k + 1] - q[k])) for k in np.flatnonzero(both)]
            free = self.checker.CheckEdgesCollisionFree(edges, parallelize=False)
            if not all(free):
                k = int(np.flatnonzero(both)[int(np.argmin(free))])
                return "collision", (f"the arm comes within the planning clearance "
                                     f"({min(self._padding_in_use):g} m) between steps {k} and "
                                     f"{k + 1} of the plan (d* {d_star_m:.3g} m)")
        return None
