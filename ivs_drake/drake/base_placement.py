"""The arm's base, placed automatically when a scenario does not give it (robot.X_WBase None).

The search (:func:`place_scenario_base`) grades base cells with
:func:`.placement.grade_cells` (joint path found, joint-limit margin, smallest singular
value of J_C, elbow up, the arm clear of the camera and of its lines of sight) along the
scenario's planned camera path: the plan from its exact images placed with the true d*
(:func:`.placement.scenario_camera_path_T`; the initial and desired poses alone when the
plan fails), subsampled to robot.base_search_path_poses poses evenly spread from the
initial pose to the desired one. The subsampled poses are far apart, so branch switches
are not judged on them (largest joint step pi): the run's joint-path check judges the
path it plans. The cells (RobotConfig's base_search_* fields) are a ring about the
target's origin: base_link upright at every height of base_search_heights_m, every
distance of base_search_radii_m and every azimuth 0, base_search_azimuth_step_deg, ...,
turned to face the target (its +x toward the target's origin). Deterministic: the first
of equally graded cells wins.

The search runs once per scenario (cached by value in this process): a campaign places
the base of its scenario once, and its trials (scenarios with the base set) share it.
When no cell lets the arm follow the path, the best graded cell is kept anyway and the
run says why it cannot reach its poses.

Example::

    scenario = with_placed_base(load_scenario("my_task.yaml"))  # robot.X_WBase set
    placement = place_scenario_base(scenario_without_base)       # where, how, how long
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..scenario import Scenario
from ..scenario.types import Pose
from .joint_path_check import ik_options
from .placement import grade_cells, scenario_camera_path_T

#: The largest joint step between the subsampled poses of the search (rad): any.
SUBSAMPLED_MAX_JOINT_STEP_RAD = math.pi


@dataclass(frozen=True)
class BasePlacement:
    """Where the base is and how it got there.

    X_WBase (4, 4) in W; placed: True when the search put it there, False when the scenario
    gives it; the rest describe the search (None without one): status and message of the
    best cell's grade ("ok": the arm follows the subsampled path), score (>= 1: every
    requirement of :class:`.placement.Requirements` met), cells graded, the path's poses
    (planned or "initial and desired"), q_start_rad (6,) the best cell's joints at the
    initial pose, time_s the search's duration."""

    X_WBase: np.ndarray
    placed: bool
    status: str | None = None
    message: str | None = None
    score: float | None = None
    cells: int | None = None
    path: str | None = None
    q_start_rad: tuple | None = None
    time_s: float | None = None

    def where(self) -> str:
        """The base's position (m) and yaw about world +z (deg), as messages show them."""
        X = self.X_WBase
        return (f"({X[0, 3]:.3f}, {X[1, 3]:.3f}, {X[2, 3]:.3f}) m, yaw "
                f"{math.degrees(math.atan2(X[1, 0], X[0, 0])):.1f} deg")

    def to_dict(self) -> dict:
        """JSON-ready: the pose as translation_m and thetau_rad, the figures as numbers."""
        pose = Pose.from_matrix(self.X_WBase)
        score = None if self.score is None or not math.isfinite(self.score) else self.score
        return {"X_WBase": {"translation_m": list(pose.translation_m),
                            "thetau_rad": list(pose.thetau_rad)},
                "placed": self.placed, "status": self.status, "message": self.message,
                "score": score, "cells": self.cells, "path": self.path,
                "q_start_rad": None if self.q_start_rad is None else list(self.q_start_rad),
                "time_s": self.time_s}


def base_cells(robot, X_WT) -> list[tuple[float, float, float, float]]:
    """The search's cells (x_m, y_m, z_m, yaw_rad) for the RobotConfig ``robot`` and the
    target at X_WT (4, 4) (module docstring), heights outermost, then distances, then
    azimuths."""
    centre = np.asarray(X_WT, dtype=float)[:2, 3]
    azimuths = np.radians(np.arange(0.0, 360.0 - 1e-9, robot.base_search_azimuth_step_deg))
    cells = []
    for z in robot.base_search_heights_m:
        for r in robot.base_search_radii_m:
            for a in azimuths:
                x, y = centre + r * np.array([math.cos(a), math.sin(a)])
                cells.append((float(x), float(y), float(z), math.atan2(-math.sin(a),
                                                                       -math.cos(a))))
    return cells


def search_path_T(scenario: Scenario) -> tuple[np.ndarray, str]:
    """(X_TC_k (M, 4, 4), what they are): the planned camera path subsampled to
    robot.base_search_path_poses poses, or the initial and desired poses when the plan
    fails."""
    try:
        path = scenario_camera_path_T(scenario)
        what = "planned"
    except ValueError:
        path = np.array([scenario.X_TC_initial(), scenario.X_TD()])
        what = "initial and desired"
    n = min(len(path), scenario.robot.base_search_path_poses)
    keep = np.unique(np.round(np.linspace(0, len(path) - 1, n)).astype(int))
    return path[keep], what


@lru_cache(maxsize=16)
def place_scenario_base(scenario: Scenario) -> BasePlacement:
    """The scenario's base: robot.X_WBase when given, else the search's best cell (module
    docstring). ValueError for a scenario without an arm (robot None)."""
    robot = scenario.robot
    if robot is None:
        raise ValueError(f"scenario {scenario.name!r} has no robot section (needed by Drake)")
    if robot.X_WBase is not None:
        return BasePlacement(robot.X_WBase.X(), placed=False)
    t0 = time.perf_counter()
    X_WT = robot.X_WT.X()
    path_T, what = search_path_T(scenario)
    target_points = np.vstack([scenario.p_TM(), *(v for v, _ in scenario.plates())])
    cells = base_cells(robot, X_WT)
    X_WB, grade, _ = grade_cells(X_WT, path_T, scenario.p_TM(), target_points, cells,
                                 ik=ik_options(robot),
                                 max_joint_step_rad=SUBSAMPLED_MAX_JOINT_STEP_RAD)
    if X_WB is None:  # every cell too near the target
        raise ValueError(f"scenario {scenario.name!r}: robot: no base cell of the search is "
                         "clear of the target (base_search_radii_m too small)")
    q0 = tuple(grade.q_path[0].tolist()) if len(grade.q_path) else None
    return BasePlacement(X_WB.GetAsMatrix4(), True, grade.status, grade.message,
                         float(grade.score), len(cells), f"{what}, {len(path_T)} poses", q0,
                         time.perf_counter() - t0)


def with_placed_base(scenario: Scenario) -> Scenario:
    """The scenario with robot.X_WBase set (:func:`place_scenario_base`), and, when it gives
    no robot.q_seed_rad, the seed set to the joints the search graded at the initial pose
    (so that the run starts on the graded branch; another pose, e.g. a campaign trial's,
    falls back to the branch seeds when it fails: :mod:`.pose_ik`). The same scenario when
    it gives its base or has no arm."""
    robot = scenario.robot
    if robot is None or robot.X_WBase is not None:
        return scenario
    placement = place_scenario_base(scenario)
    seed = robot.q_seed_rad if robot.q_seed_rad is not None else placement.q_start_rad
    return replace(scenario, robot=replace(robot, X_WBase=Pose.from_matrix(placement.X_WBase),
                                           q_seed_rad=seed))

