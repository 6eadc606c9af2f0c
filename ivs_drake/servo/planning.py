"""From a scenario and two images to a planned image trajectory (phases a-c of sec. 1).

This is the method as the robot runs it, with only what it may know: the intrinsics,
the desired image s*, the initial image s_i, which marks lie on the reference plane,
which (mark, part) pairs to guard (or "auto": found from the reconstruction), and the
rough estimate of d*. No 3D model is used.

Planning has two stages (docs/method.md, "Two stages"): stage one is the paper's modified
potential field (:mod:`.core.planner`); the global stage (:mod:`.core.global_planner`)
searches when stage one stalls, diverges, times out, or returns a path that fails a
constraint of :mod:`.core.path_constraints` or the caller's ``accept`` test (the arm's
joint-path check). ``planner.method`` (or ``method=``) chooses: "auto" (both, in that
order), "potential-field" (stage one alone), "global" (the global stage alone). The caller
may also give the robot's reach test (``reachable``: in a Drake run, the arm's and its
workcell's, :mod:`.drake.workcell_check`): the global stage then searches only configurations
the arm can reach (docs/method.md sec. 10.3).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..core.constraint_params import ACTIVE_BY_POTENTIALS, ConstraintParams
from ..core.global_planner import rrt_connect
from ..core.guarded_pairs import auto_guarded_pairs
from ..core.path_batches import robot_test
from ..core.path_constraints import PathConstraints
from ..core.plan import Plan, failed_plan
from ..core.planar_choice import AmbiguousReconstruction
from ..core.planner import plan_path, plan_through
from ..core.prediction import Y_of
from ..core.reconstruction import Reconstruction, at_rest, check_reconstruction, reconstruct
from ..core.timing import ImageTrajectory, hold_trajectory, timing_law
from ..scenario import Scenario
from ..scenario.choices import PLANNERS, POTENTIALS, check_option
from .supervisor import rms_error_px

#: The plan status of a path that fails a constraint, by the constraint: a border violation
#: whose every mark stays in the image (its worst one inside) is "border_margin" instead
#: (:func:`status_of`).
STATUS_OF_CONSTRAINT = {"border": "fov_exit", "occlusion": "occluded", "facing": "occluded",
                        "depth": "fov_exit"}


@dataclass(frozen=True)
class PlannedTask:
    """The reconstruction (None when it failed), the plan and, when the plan reached the
    goal, its timing law."""

    recon: Reconstruction | None
    plan: Plan
    trajectory: ImageTrajectory | None


def constraint_params(scenario: Scenario, potentials: str | None, guarded_pairs,
                      buffer_px: float = 0.0, buffer_deg: float = 0.0) -> ConstraintParams:
    """The path constraints of the scenario for the given potentials (None: the scenario's)
    and guarded pairs (0-based (mark, part) indices); buffer_px and buffer_deg tighten the
    pixel and angle thresholds (the global search's margins). Unbuffered, they are also
    stage one's task (:func:`ivs_drake.core.planner.plan_path`): the image, the pairs, the
    parts, and which potentials the active constraints call for."""
    c, cam = scenario.planner.constraints, scenario.camera
    return ConstraintParams(
        width_px=cam.width_px, height_px=cam.height_px,
        border_margin_px=c.border_margin_px + buffer_px,
        xi_px=scenario.planner.xi_px + buffer_px, min_depth_ratio=c.min_depth_ratio,
        max_view_angle_rad=np.radians(max(c.max_view_angle_deg - buffer_deg, 1.0)),
        guarded_pairs=tuple(tuple(int(i) for i in pair) for pair in guarded_pairs),
        part_points=_part_points(scenario),
        active=ACTIVE_BY_POTENTIALS[_potentials(scenario, potentials)],
        relax_distance=c.relax_distance, relax_tolerance_px=c.relax_tolerance_px,
        relax_tolerance_rad=np.radians(c.relax_tolerance_deg),
        check_step_px=c.check_step_px,
        mark_names=tuple(scenario.mark_ids()), part_names=tuple(scenario.part_names()))


def plan_task(scenario: Scenario, s_star, s_initial, potentials: str | None = None, *,
              method: str | None = None,
              accept: Callable[[np.ndarray], tuple[str, str] | None] | None = None,
              reachable: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
              X_DC_prior=None, robot_tests: Callable | None = None) -> PlannedTask:
    """Reconstruct (sec. 3.1), plan (sec. 3.2-3.5, two stages) and time (sec. 4).

    Args:
        s_star: (n, 2) desired image (pixels), s_initial: (n, 2) initial image.
        potentials: overrides scenario.planner.potentials; it also selects the enforced
            constraints (``none``: depth only; ``visibility``: border and depth; ``both``:
            all), so that the paper's Fig. 5 and 6 keep their outcomes.
        method: overrides scenario.planner.method ("auto", "potential-field", "global").
        accept: optional test of a planned path Y (N, 6): None to accept it, ("ok",
            warning) to accept it with a warning (kept in plan.warnings), ("weak", warning)
            to accept it only when no other path is found, else (status, why), e.g.
            ("joint_limit", ...) from the arm's joint-path check. A refused (or weak) path
            makes "auto" try the global stage, and the global stage search again
            (scenario.planner.global_stage.restarts); the first weak path is the fallback;
            a plan that fails keeps the last refusal's status.
        reachable: optional callable(Y (N, 6), Y_start (6,)) -> (N,) bool: the
            configurations the robot can reach, the camera starting at Y_start (the
            reconstruction's Y_i), Y's rows a path in order. The global stage's search keeps
            to them (:class:`.core.path_constraints.PathConstraints`, "Reach"); stage one's
            path is judged by ``accept`` alone. A callable with a third parameter
            ``starts`` is asked several paths at once (starts: the first row of each, a
            configuration alone a path of one row), one without it one path at a time.
        X_DC_prior: optional (4, 4) camera displacement C in D that the robot measures
            (in a Drake run: the arm's forward kinematics at the taught and the first joint
            readings, through the camera mount estimate); it only chooses between the two
            decompositions of a planar homography (:func:`reconstruct_task`).
        robot_tests: optional callable(recon) -> (accept, reachable), for tests that need
            the reconstruction (in a Drake run, the arm's and its workcell's,
            :func:`ivs_drake.drake.plan_tests.arm_plan_tests`); they replace ``accept`` and
            ``reachable``.

    Two images that already agree (RMS distance <= control.converged_error_px) need no
    plan: the plan is the goal alone (one configuration, Y = 0) and the trajectory holds s*
    (:func:`.core.timing.hold_trajectory`), so the law regulates at once.
    """
    method = check_option("method", scenario.planner.method if method is None else method,
                          PLANNERS)
    potentials = _potentials(scenario, potentials)
    K = scenario.camera.intrinsics().K
    recon, failure = reconstruct_task(scenario, s_star, s_initial, X_DC_prior)
    if failure is not None:
        return PlannedTask(None, failure, None)
    if robot_tests is not None:
        accept, reachable = robot_tests(recon)
    pairs = _guarded_pairs(scenario, recon, K)
    task = constraint_params(scenario, potentials, pairs)
    constraints = PathConstraints(recon, K, task, Y_of(recon))
    if recon.chosen_by == "at rest":  # nothing to plan: the goal alone, held
        plan = plan_through(recon, K, scenario.planner, task, np.zeros((1, 6)),
                            "the two images already agree: nothing to plan",
                            time.perf_counter())
        plan = replace(plan, check=constraints.check_path(plan.Y), executable=True)
        return PlannedTask(recon, plan, hold_trajectory(plan.s[0], plan.rho[0]))
    accept = accept or (lambda Y: None)
    plan = weak = None
    if method != "global":
        plan, weak = _judged(plan_path(recon, K, scenario.planner, task), constraints, accept,
                             potentials)
    if method == "global" or (method == "auto" and not plan.ok):
        plan = _global_stage(scenario, recon, K, potentials, pairs, constraints, accept, plan,
                             weak, reachable)
    elif weak is not None:  # stage one alone: its path, followable at some d* scales only
        plan = weak
    trajectory = None
    if plan.ok:
        trajectory = timing_law(plan.Y, plan.s, plan.rho, scenario.camera.period_s)
    return PlannedTask(recon, plan, trajectory)


def reconstruct_task(scenario: Scenario, s_star, s_initial, X_DC_prior=None
                     ) -> tuple[Reconstruction | None, Plan | None]:
    """(recon, None), or (None, a failed plan saying why), of the scaled Euclidean
    reconstruction of sec. 3.1 between s_star and s_initial (n, 2), checked against the
    assumed centroid noise (:func:`.core.reconstruction.check_reconstruction`).

    Two images within control.converged_error_px RMS of each other are a camera at rest
    (:func:`.core.reconstruction.at_rest`). A planar target's two decompositions are told
    apart by X_DC_prior (4, 4, optional: the displacement the robot measures) and the
    scenario's ``reconstruction`` section (:func:`.core.planar_choice.choose_planar`);
    when they stay indistinguishable the status is "reconstruction_ambiguous"."""
    K, n = scenario.camera.intrinsics().K, len(scenario.mark_ids())
    plane_idx = scenario.reference_indices()
    if rms_error_px(s_initial, s_star) <= scenario.control.converged_error_px:
        return at_rest(s_star, s_initial, K, plane_idx), None
    config = scenario.reconstruction
    try:
        recon = reconstruct(s_star, s_initial, K, plane_idx=plane_idx,
                            n_star_prior=config.n_star_prior_unit(), X_DC_prior=X_DC_prior,
                            prior_margin_rad=config.prior_margin_rad())
        # its quality: the reprojection error against the noise, the conditioning of rho*
        check_reconstruction(recon, K, **scenario.reconstruction_check())
    except AmbiguousReconstruction as error:
        return None, failed_plan("reconstruction_ambiguous", f"reconstruction: {error}", n, 0)
    except ValueError as error:  # e.g. a pure rotation: n* and the depths are undetermined
        return None, failed_plan("reconstruction_failed", f"reconstruction: {error}", n, 0)
    return recon, None



def accepts(verdict) -> bool:
    """Whether a verdict of an ``accept`` test (:func:`plan_task`) lets the path be run:
    None, ("ok", warning) or ("weak", warning)."""
    return verdict is None or verdict[0] in ("ok", "weak")


def _judged(plan: Plan, constraints: PathConstraints, accept, potentials: str):
    """A stage-one plan that reached the goal, checked against the constraints and
    ``accept`` (docs/method.md sec. 10.1). Returns (plan, weak): weak is the executable form
    of a path ``accept`` calls weak (the fallback when nothing better is found), else None."""
    if not plan.ok:
        return plan, None
    check = constraints.check_path(plan.Y)
    if not check.ok:
        return replace(plan, status=status_of(check, check.violated), check=check,
                       executable=False,
                       message=f"the path fails a constraint: {check.violation}"), None
    verdict = accept(plan.Y)
    if verdict is not None and verdict[0] == "weak":
        return (replace(plan, status="unreachable", check=check, message=verdict[1],
                        executable=False), _accepted(plan, check, verdict, potentials))
    if verdict is not None and verdict[0] != "ok":
        return replace(plan, status=verdict[0], check=check, message=verdict[1],
                       executable=False), None
    return _accepted(plan, check, verdict, potentials), None


def _accepted(plan: Plan, check, verdict, potentials: str) -> Plan:
    """An executable plan. Its status is the verdict on EVERY constraint: a path that fails
    one its potentials do not enforce (the paper's Fig. 5 and 6) says so, with a warning,
    and is still run as asked."""
    warnings = _warnings(verdict)
    unenforced = check.first_violation()
    if not unenforced:
        return replace(plan, check=check, warnings=warnings, executable=True)
    note = (f"the path fails a constraint that potentials '{potentials}' do not enforce: "
            f"{unenforced}; it is run as asked")
    return replace(plan, status=status_of(check, check.first_violated()), message=note,
                   check=check, warnings=(*warnings, note), executable=True)


def status_of(check, name: str) -> str:
    """The plan status of a path failing the constraint ``name`` (:class:`PathCheck`
    ``check``): STATUS_OF_CONSTRAINT's, except "border_margin" for a border violation
    whose worst mark is still in the image (it enters the margin, it does not leave)."""
    if name == "border" and not check.worst[name].outside:
        return "border_margin"
    return STATUS_OF_CONSTRAINT[name]


def _warnings(verdict) -> tuple:
    """The warnings of an accepting verdict of ``accept`` (None or ("ok", warning))."""
    return () if verdict is None else (verdict[1],)


def _global_stage(scenario, recon, K, potentials, pairs, constraints, accept,
                  stage_one: Plan | None, weak: Plan | None = None, reachable=None) -> Plan:
    """Search with the global stage, restarting with new seeds when a path is refused or
    weak; ``weak``: stage one's weak path, the fallback (else the first weak global one);
    ``reachable``: the robot's reach test (:func:`plan_task`), or None."""
    t0 = time.perf_counter()
    g = scenario.planner.global_stage
    Y_start = Y_of(recon)
    searched = every_pair_at_risk(scenario, recon, K, pairs)
    if searched != list(pairs):  # a global path is judged on every pair at risk
        constraints = PathConstraints(recon, K, constraint_params(scenario, potentials,
                                                                  searched), Y_start)
    search = PathConstraints(recon, K, constraint_params(
        scenario, potentials, searched, g.buffer_px, g.buffer_deg), Y_start,
        reachable=None if reachable is None else robot_test(reachable, Y_start))
    iterations, reasons, status, grown = 0, [], "unreachable", None
    for restart in range(g.restarts + 1):
        result = rrt_connect(search, Y_of(recon), g, eps=scenario.planner.eps,
                             seed=g.seed + restart, grown=grown)
        grown = result.trees  # out of budget: the next search grows these trees on
        iterations += result.iterations
        figures = {"method": g.method, "iterations": iterations, "restarts": restart,
                   "time_s": time.perf_counter() - t0, "nodes": result.nodes, **result.stats}
        if result.Y is None:
            reasons.append(result.message)
            if "configuration violates" in result.message:
                break  # the start or the goal: no other seed can help
            continue
        check = constraints.check_path(result.Y)
        verdict = ("unreachable", check.violation) if check.violation else accept(result.Y)
        if accepts(verdict):
            plan = plan_through(recon, K, scenario.planner, constraints.p, result.Y,
                                f"global stage: a path of {len(result.Y) - 1} steps "
                                f"({restart} restarts)", t0)
            plan = replace(plan, stage="global", global_stage=figures,
                           stage_one=_summary(stage_one), time_s=plan.time_s +
                           (stage_one.time_s if stage_one is not None else 0.0))
            if verdict is None or verdict[0] == "ok":
                return _accepted(plan, check, verdict, potentials)
            weak = weak or _accepted(plan, check, verdict, potentials)
        status = "unreachable" if verdict[0] == "weak" else verdict[0]
        reasons.append(verdict[1])
    if status == "collision":  # a refused plan: no arm moved, nothing collided
        status = "unreachable"
    if weak is not None:  # no path the arm follows at the d* estimate: the best there is
        return replace(weak, global_stage=figures, time_s=time.perf_counter() - t0 +
                       (stage_one.time_s if stage_one is not None else 0.0))
    message = "no safe path found by the global stage: " + "; ".join(dict.fromkeys(reasons))
    if stage_one is not None:
        message = f"stage one: {stage_one.message}; {message}"
    n = len(recon.kappa)
    plan = stage_one if stage_one is not None and len(stage_one.Y) else failed_plan(
        "unreachable", message, n, len(pairs))
    return replace(plan, status=status, message=message, stage="global", executable=False,
                   global_stage=figures, stage_one=_summary(stage_one),
                   guarded_pairs=tuple(pairs), time_s=time.perf_counter() - t0 +
                   (stage_one.time_s if stage_one is not None else 0.0))


def _summary(plan: Plan | None) -> dict | None:
    return None if plan is None else {"status": plan.status, "message": plan.message,
                                      "time_s": plan.time_s}


def every_pair_at_risk(scenario: Scenario, recon, K, pairs) -> list[tuple[int, int]]:
    """The pairs the global stage guards: ``pairs`` (the scenario's, as stage one guards
    them) and every pair of the reconstruction's rule
    (:func:`~ivs_drake.core.guarded_pairs.auto_guarded_pairs`: a mark behind another part's
    plane), in (mark, part) order: 0-based (mark, part) tuples.

    Stage one's path stays near the straight line of the paper, where the scenario's
    pairs are the ones its plates can hide; a global path may go anywhere the arm and the
    workcell let it, where any part whose plane a mark lies behind can come between the
    camera and the mark (docs/method.md sec. 10.3)."""
    rule = auto_guarded_pairs(recon, K, _part_points(scenario))
    return sorted({(int(j), int(p)) for j, p in pairs} | set(rule))


def _guarded_pairs(scenario: Scenario, recon, K) -> list[tuple[int, int]]:
    if scenario.planner.guarded_pairs == "auto":
        return auto_guarded_pairs(recon, K, _part_points(scenario))
    return scenario.guarded_pair_indices()


def _part_points(scenario: Scenario) -> tuple:
    return tuple(tuple(int(i) for i in part) for part in scenario.part_points())


def _potentials(scenario: Scenario, potentials: str | None) -> str:
    """``potentials``, or the scenario's when None; ValueError when unknown."""
    return check_option("potentials", scenario.planner.potentials if potentials is None
                        else potentials, POTENTIALS)
