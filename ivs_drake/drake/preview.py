"""Preview a task before the arm moves: the two camera images and every check a run makes.

``ivs-drake preview`` (and :func:`preview_task`) runs the run's own pre-run sequence
(:func:`ivs_drake.drake.prepare.prepare_run`), rendered and for the planned law: it renders
the initial and the desired images with the TRUE camera (what the run's camera sees, its
pixel noise included, and its feature extractor finds) and makes, without simulating
anything, the checks :func:`ivs_drake.drake.run.run_drake` makes before its loop starts
(the figures and the preview's folder: :mod:`ivs_drake.report.preview_figures`):

==================  ===================================================================
base                (only when robot.X_WBase is not given) where the base placement
                    search put the base (:mod:`.base_placement`; WARN when its best cell
                    does not let the arm follow the path)
initial pose        inverse kinematics of the initial camera pose (run: ``unreachable``)
desired pose        inverse kinematics of the desired camera pose (run: ``unreachable``)
desired image       every mark found in the taught image (run: ``feature_lost``); the
                    goal's safety: every mark inside the image, every guarded mark
                    outside its part's hull (the planner refuses a goal that is not)
initial image       the same for the first image (the start's safety)
reconstruction      the scaled Euclidean reconstruction and its reprojection error
                    (run: ``reconstruction_failed``); WARN above REPROJECTION_WARN_PX
plan                the two-stage plan with the run's joint-path ``accept`` test and its
                    reach test (:func:`ivs_drake.servo.planning.plan_task`, :mod:`.reach`) and
                    the run's expected length
constraints         the plan's smallest margin per constraint (border, occlusion, depth,
                    facing); a constraint the potentials do not enforce is reported from
                    the predicted path (WARN when the path breaks it: the run will fail)
joint path          the arm's joint-path check of the planned camera path (phase b,
                    ``joint_path_verdict``: the run's own test)
==================  ===================================================================

A verdict is PASS, WARN (the run can start, but look), FAIL (the run would stop before
moving, or the check itself fails) or SKIP (an earlier failure leaves nothing to check).
The task is ready when no check FAILs. When the arm cannot reach a pose, the images are
rendered with a free camera (no arm) so that the other checks still run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..core.camera import border_margin, disk_touches_border
from ..core.constraint_params import CONSTRAINTS
from ..core.potentials import occlusion_distances
from ..scenario import Scenario
from ..scenario.run_config import check_run_options
from ..servo.planning import PlannedTask, accepts
from ..servo.true_camera import TrueCamera
from .base_placement import place_scenario_base
from .plan_tests import reconstructed_marks_D
from .prepare import prepare_run, with_run_options
from .workcell_check import WorkcellCheck

PASS, WARN, FAIL, SKIP = "PASS", "WARN", "FAIL", "SKIP"
#: How the preview says what chose a reconstruction (Reconstruction.chosen_by), when it
#: is worth saying (docs/method.md sec. 4, "Planar targets").
CHOSEN_BY_TEXT = {"images": "; planar: the images chose the decomposition",
                  "arm": "; planar: the arm's measured displacement chose the decomposition",
                  "normal prior": "; planar: reconstruction.n_star_prior chose the decomposition",
                  "either": "; planar: both decompositions agree",
                  "at rest": "; the two images already agree: nothing to plan"}
#: A reprojection error of the reconstruction above this (pixels RMS) is a warning: the
#: images do not fit one rigid motion of the model's points well (wrong intrinsics or
#: reference plane, a mismatched mark); rendered images give about 0.1 px.
REPROJECTION_WARN_PX = 1.0
#: The files written to the preview's folder.
FILES = {"initial": "initial_image.png", "desired": "desired_image.png",
         "scene": "scene.png", "report": "preview.json"}


@dataclass(frozen=True)
class Check:
    """One check's verdict (PASS, WARN, FAIL or SKIP), its one-line figure and its data."""

    name: str
    verdict: str
    figure: str
    data: dict = field(default_factory=dict)

    def line(self) -> str:
        return f"{self.verdict}  {self.name:<15} {self.figure}"


@dataclass
class Preview:
    """The outcome of :func:`preview_task`.

    Attributes:
        checks: in the order a run makes them. ready: no check failed. reason: the first
            failure's name and figure ('' when ready).
        images: {"initial", "desired"} (H, W, 4) RGBA rendered by the true camera.
        features: {"initial", "desired"} (n, 2) marks found (NaN where not).
        found: {"initial", "desired"} (n,) bool. task: the PlannedTask (None when it
            could not be planned). time_s: wall-clock time of the preview.
    """

    scenario: str
    potentials: str
    planner: str
    checks: list
    images: dict
    features: dict
    found: dict
    task: PlannedTask | None
    time_s: float

    @property
    def ready(self) -> bool:
        return not any(c.verdict == FAIL for c in self.checks)

    @property
    def reason(self) -> str:
        failed = [c for c in self.checks if c.verdict == FAIL]
        return f"{failed[0].name}: {failed[0].figure}" if failed else ""

    def check(self, name: str) -> Check:
        return next(c for c in self.checks if c.name == name)

    def lines(self) -> list[str]:
        return [c.line() for c in self.checks]

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "potentials": self.potentials,
                "planner": self.planner, "ready": self.ready, "reason": self.reason,
                "time_s": self.time_s,
                "checks": [{"name": c.name, "verdict": c.verdict, "figure": c.figure,
                            **({"data": c.data} if c.data else {})} for c in self.checks],
                "features_px": {k: _nan_to_none(v) for k, v in self.features.items()},
                "files": {k: v for k, v in FILES.items()}}


def preview_task(scenario: Scenario, *, potentials: str | None = None,
                 planner: str | None = None) -> Preview:
    """Render both images and run a run's checks before moving (module docstring): the
    run's own pre-run sequence (:func:`.prepare.prepare_run`, complete), rendered, for the
    planned law.

    Args:
        potentials, planner: override the scenario's planner.potentials and planner.method
            (:func:`ivs_drake.scenario.run_config.apply_run_options`), as for
            :func:`ivs_drake.drake.run.run_drake`; the base is placed for the scenario as
            given.
    Raises ValueError when the scenario has no robot section, an option is unknown or its
    renderer cannot start (truth.renderer gl without an X display).
    """
    t0 = time.perf_counter()
    check_run_options(potentials=potentials, planner=planner)  # before the search
    placement = place_scenario_base(scenario)
    prepared = prepare_run(with_run_options(scenario, mode="rendered", controller="planned",
                                            potentials=potentials, planner=planner),
                           complete=True)
    scenario, task = prepared.scenario, prepared.task
    checks = [] if not placement.placed else [Check(
        "base", PASS if placement.status == "ok" else WARN,
        f"placed at {placement.where()} by the search ({placement.cells} cells, "
        f"{placement.time_s:.1f} s; its best: {placement.status}, score "
        f"{placement.score:.3g})", placement.to_dict())]
    checks += [_pose_check(which, prepared.poses[which]) for which in ("initial", "desired")]
    W, H = scenario.camera.width_px, scenario.camera.height_px
    images, features, found, behind = {}, {}, {}, {}
    for which, taken in prepared.images.items():
        images[which] = taken.rgba if taken.rgba is not None else np.zeros((H, W, 4),
                                                                              np.uint8)
        behind[which] = ~(taken.depth > 0)
        features[which], found[which] = taken.uv, taken.found & ~behind[which]
    pairs = (list(task.plan.guarded_pairs) if task is not None and task.recon is not None
             else scenario.guarded_pair_indices())
    for which in ("desired", "initial"):
        checks.append(_image_check(scenario, which, features[which], found[which],
                                   behind[which], pairs))
    arm_ok = prepared.q("initial") is not None
    if task is None:
        why = "needs every mark in both images"
        checks += [Check(name, SKIP, why) for name in ("reconstruction", "plan", "constraints",
                                                       "joint path")]
    else:
        checks += _plan_checks(scenario, task, arm_ok, prepared.verdicts)
        if task.plan.ok and arm_ok and not scenario.workcell.empty:
            checks.append(_workcell_check(scenario, task, prepared.kin, prepared.q("initial"),
                                          prepared.X_WC["initial"], prepared.X_DC_prior))
    return Preview(scenario.name, scenario.planner.potentials, scenario.planner.method,
                   checks, images, features, found, task, time.perf_counter() - t0)


def _pose_check(which: str, pose) -> Check:
    """The inverse kinematics of the ``which`` pose (a :class:`.pose_ik.PoseSolution`)."""
    error = pose.error
    data = {"position_error_m": error.position_m, "rotation_error_rad": error.rotation_rad}
    if pose.ok:
        return Check(f"{which} pose", PASS, f"the arm reaches it: {error} (from {pose.seed})",
                     data)
    return Check(f"{which} pose", FAIL, f"the arm cannot reach it: {pose.reason}", data)


def why_not_found(scenario: Scenario, which: str, missing) -> list[str]:
    """Per mark index of ``missing``, why the true camera at the ``which`` pose ("initial"
    or "desired") does not show it, from its exact view (ray casting, projection, the
    disk's image), and what to change: e.g. "mark 4 hidden by P2 in the initial image: move
    the initial pose or drop mark 4"."""
    ids, names = scenario.mark_ids(), scenario.occluder_names()
    pose = "initial pose" if which == "initial" else "desired pose"
    X_TC = scenario.X_TC_initial() if which == "initial" else scenario.X_TD()
    truth = TrueCamera(scenario)
    view = truth.view(X_TC)
    W, H = scenario.camera.width_px, scenario.camera.height_px
    low, high = scenario.vision.min_area_px, scenario.vision.max_area_px
    out = []
    for j in missing:
        mark = f"mark {ids[j]}"
        if not view.depth[j] > 0:
            cause, fix = "is behind the camera", f"turn the {pose} toward the target"
        elif view.hidden[j]:
            k, parts = int(view.hidden_by[j]), len(scenario.part_names())
            if k == scenario.mark_part_index()[j]:
                cause = f"faces away from the camera (its plate {names[k]} seen from behind)"
                fix = f"move the {pose} in front of {names[k]} or drop {mark}"
            elif k < parts:
                cause, fix = f"is hidden by plate {names[k]}", f"move the {pose} or drop {mark}"
            else:
                cause, fix = f"is hidden by {names[k]}", f"move the {pose} or {names[k]}"
        elif disk_touches_border(view.margin_px[j], view.radius_px[j]):
            cause = "is cut by the image border" if view.margin_px[j] >= 0 else \
                "projects outside the image"
            fix = f"move the {pose} so the marks sit inside the {W} x {H} px image"
        elif not low <= view.area_px[j] <= high:
            cause = (f"makes a {view.area_px[j]:.1f} px^2 disk in the image, outside the "
                     f"extractor's [{low:g}, {high:g}] px^2")
            fix = "bring the camera nearer or farther, or change vision.min_area_px / max_area_px"
        else:
            cause = "is in view, but no blob of the rendered image was matched to it"
            fix = "check vision.threshold_gray and vision.gate_px, and the scene's lights"
        out.append(f"{mark} {cause} in the {which} image: {fix}")
    return out


def _image_check(scenario, which, uv, found, behind, pairs) -> Check:
    """Every mark found; inside the image; guarded marks outside their parts' hulls."""
    ids = np.asarray(scenario.mark_ids())
    name = f"{which} image"
    data = {"found": int(found.sum()), "marks": len(found)}
    if behind.any():
        return Check(name, FAIL, f"marks {ids[behind].tolist()} are behind the camera", data)
    if not found.all():
        return Check(name, FAIL, f"{found.sum()}/{len(found)} marks found: "
                     + "; ".join(why_not_found(scenario, which, np.flatnonzero(~found))), data)
    W, H = scenario.camera.width_px, scenario.camera.height_px
    margin = border_margin(uv, W, H)
    data["border_margin_px"] = float(margin.min())
    text = (f"{len(found)}/{len(found)} marks found; border margin {margin.min():.1f} px "
            f"(mark {ids[int(np.argmin(margin))]})")
    if pairs:
        distance = occlusion_distances(uv, pairs, scenario.part_points())
        k = int(np.argmin(distance))
        mark, part = scenario.guarded_pair_names(pairs)[k]
        data["guarded_distance_px"] = float(distance[k])
        text += f"; guarded marks >= {distance[k]:.1f} px from a part's hull (mark {mark}, {part})"
        if distance[k] <= 0 and scenario.planner.potentials == "both":
            return Check(name, FAIL, f"not safe: {text}", data)
    return Check(name, PASS, text, data)


def _plan_checks(scenario, task: PlannedTask, arm_ok, accepted) -> list[Check]:
    """The reconstruction, the plan, its constraints and its joint path (module docstring);
    accepted: [(poses, verdict)] of every path the joint-path test judged."""
    potentials = scenario.planner.potentials
    plan, recon = task.plan, task.recon
    if recon is None:
        return [Check("reconstruction", FAIL, plan.message.removeprefix("reconstruction: ")),
                Check("plan", SKIP, "no reconstruction"), Check("constraints", SKIP, "no plan"),
                Check("joint path", SKIP, "no plan")]
    rms = recon.rms_reprojection_px
    checks = [Check("reconstruction", PASS if rms <= REPROJECTION_WARN_PX else WARN,
                    f"reprojection error {rms:.3f} px RMS"
                    + ("" if rms <= REPROJECTION_WARN_PX else
                       f" (> {REPROJECTION_WARN_PX} px: check the intrinsics and the marks)")
                    + CHOSEN_BY_TEXT.get(recon.chosen_by, ""),
                    {"rms_reprojection_px": rms, "chosen_by": recon.chosen_by})]
    stage = "the global stage" if plan.stage == "global" else "the potential field"
    data = {"status": plan.status, "stage": plan.stage, "steps": max(len(plan.Y) - 1, 0),
            "time_s": plan.time_s, "global_stage": plan.global_stage}
    if plan.ok:
        hold = scenario.control.converged_hold_s
        duration = task.trajectory.duration_s
        data.update(path_duration_s=duration, expected_run_s=duration + hold)
        extra = ""
        if plan.global_stage:
            g = plan.global_stage
            extra = f", {g.get('iterations')} iterations, {g.get('restarts')} restarts"
        reached = (f"reaches the goal by {stage} in {len(plan.Y) - 1} steps "
                   f"({plan.time_s:.2f} s{extra})")
        if plan.status == "converged":
            checks.append(Check("plan", PASS, f"{reached}; the run should converge at about "
                                f"{duration + hold:.1f} s (path {duration:.1f} s + hold "
                                f"{hold:g} s)", data))
        else:  # executable, but it fails a constraint its potentials do not enforce
            checks.append(Check("plan", WARN, f"{plan.status}: {reached}, but the path fails "
                                f"a constraint potentials {potentials!r} do not enforce (see "
                                f"constraints); it runs as asked (path {duration:.1f} s)",
                                data))
    else:
        checks.append(Check("plan", FAIL, f"{plan.status}: {plan.message}", data))
    checks.append(_constraints_check(plan))
    if not arm_ok:
        checks.append(Check("joint path", SKIP, "the arm cannot reach the initial pose"))
    elif not accepted:
        checks.append(Check("joint path", SKIP, "no path to check" if not plan.ok else
                            "not checked"))
    elif plan.ok:  # the plan's path is the last one the check accepted
        kept = [verdict for _, verdict in accepted if accepts(verdict)]
        refused = len(accepted) - len(kept)
        before = f" ({refused} paths refused before)" if refused else ""
        data = {"checked_paths": len(accepted), "refused_paths": refused}
        if kept and kept[-1] is not None:  # accepted with a warning (another d*, ...)
            checks.append(Check("joint path", WARN, kept[-1][1] + before, data))
        else:
            checks.append(Check("joint path", PASS, "the arm can follow the planned path "
                                f"({len(plan.Y)} poses){before}", data))
    else:
        poses, verdict = accepted[-1]
        if accepts(verdict):
            checks.append(Check("joint path", SKIP, "the last path checked was accepted, but "
                                "the plan failed"))
        else:
            checks.append(Check("joint path", FAIL, f"{verdict[0]}: {verdict[1]}",
                                {"poses": poses, "status": verdict[0]}))
    return checks


def _workcell_check(scenario, task: PlannedTask, kin, q_initial, X_WC_initial, X_DC) -> Check:
    """The plan against the workcell: the arm's smallest clearance along it (at the d* the
    planner placed it with) and any obstacle that would hide a mark
    (:class:`.workcell_check.WorkcellCheck`)."""
    cell = WorkcellCheck(scenario, kin, q_initial, X_WC_initial, reconstructed_marks_D(
        task.recon, scenario.camera.intrinsics().K), None if X_DC is None else X_DC[:3, 3])
    Y = task.plan.Y
    verdict = cell.path_verdict(Y, Y[0])
    nearest = cell.clearance_along(Y, Y[0])
    data = {"min_clearance_m": None if nearest is None else nearest[0],
            "min_clearance_pair": None if nearest is None else nearest[1]}
    near = ("no geometry within 0.5 m of the arm" if nearest is None else
            f"smallest clearance {100 * nearest[0]:.1f} cm ({nearest[1]}) at step "
            f"{nearest[2]} of {len(Y) - 1}")
    if verdict is not None:
        return Check("workcell", FAIL, f"{verdict[0]}: {verdict[1]}; {near}", data)
    low = nearest is not None and nearest[0] < scenario.workcell.planning_clearance_m
    return Check("workcell", WARN if low else PASS, f"{near}; no obstacle hides a mark", data)


def _constraints_check(plan) -> Check:
    """The smallest margin of each constraint along the plan (module docstring)."""
    check = plan.check
    if check is None:  # stage one stopped before the goal: no path to check
        return Check("constraints", SKIP, "the plan did not reach the goal")
    units = {"border": ("px", 1.0), "occlusion": ("px", 1.0), "depth": ("", 1.0),
             "facing": ("deg", np.degrees(1.0))}
    parts, data, warnings = [], {"margins": {}}, []
    for name in CONSTRAINTS:
        margin = check.margins.get(name)
        unit, scale = units[name]
        if margin is not None:
            data["margins"][name] = margin
            parts.append(f"{name} {scale * margin:+.2f}{' ' + unit if unit else ''}")
    # Constraints the potentials do not enforce: what the predicted path does.
    if check.margins.get("border") is None and len(plan.border_margin_px):
        low = float(np.min(plan.border_margin_px))
        data["predicted_border_margin_px"] = low
        parts.append(f"border not enforced (predicted margin {low:.1f} px)")
        if low <= 0:
            warnings.append("the predicted image leaves the image border: the run will end "
                            "fov_exit")
    occ = np.asarray(plan.occlusion_distance_px)
    if check.margins.get("occlusion") is None and occ.size:
        low = float(np.nanmin(occ))
        data["predicted_occlusion_distance_px"] = low
        parts.append(f"occlusion not enforced (predicted distance {low:.1f} px)")
        if low <= 0:
            warnings.append("a guarded mark enters a part's hull along the path: the run may "
                            "end occluded")
    text = "margins: " + ", ".join(parts)
    if not check.ok and plan.ok:  # (a plan made before every constraint was judged)
        return Check("constraints", WARN, f"{check.violation} ({text})", data)
    if not check.ok:
        return Check("constraints", FAIL, f"{check.violation} ({text})", data)
    if warnings:
        return Check("constraints", WARN, f"{'; '.join(warnings)} ({text})", data)
    return Check("constraints", PASS, text, data)


def _nan_to_none(array) -> list:
    return [[None if not np.isfinite(x) else float(x) for x in row]
            for row in np.asarray(array, dtype=float)]
