"""Random obstacles where they matter, for campaigns (``ivs-drake campaign --obstacles K``).

A trial's K obstacles are drawn, one after the other, from
``numpy.random.default_rng([seed, trial, 2])`` (a stream of their own: the trial's pose and
noise, :mod:`ivs_drake.campaign.sampling`, are unchanged). Each is a box, a cylinder or a
sphere (equally likely) of a size drawn from :data:`SIZES_M`, at a place drawn where a plan
must reckon with it:

- "sight" (probability 1/2): on a line of sight of the straight-line camera path, at a
  point p = p_C(lam) + mu (p_WM_j - p_C(lam)) with p_C(lam) the camera centre at a fraction
  lam ~ U(0.15, 0.85) of the straight line from the initial to the desired camera, a mark j
  drawn uniformly, mu ~ U(SIGHT_FRACTION) = U(0.1, 0.3);
- "arm": near the arm's straight-line joint path, at the origin of the forearm, wrist 1 or
  wrist 2 link (drawn uniformly) at the joints (1 - lam) q_initial + lam q_desired, moved
  by the obstacle's size plus U(0, 0.06) m in a uniformly random direction.

A cylinder's axis and a box's orientation are uniformly random. A draw is refused, and
drawn again (up to max_attempts per obstacle), when it intersects the target (the
scenario loader's check), hides a mark in the first or the desired image (the true
camera), or puts the arm at the initial or the desired joints within the planning
clearance of it (no method could start or finish). The drawn obstacles are added to the
scenario's workcell after its own.
"""

from __future__ import annotations

import numpy as np

from ..core.global_planner import random_thetau
from ..scenario import Scenario, with_overrides
from ..servo.true_camera import TrueCamera
from .arm import ArmKinematics
from .collision_model import collision_checker
from .pose_ik import solve_task_poses

#: The size ranges (m): a sphere's radius, a cylinder's radius and length, a box's sides.
SIZES_M = {"sphere": (0.01, 0.025), "cylinder_radius": (0.005, 0.015),
           "cylinder_length": (0.04, 0.15), "box": (0.015, 0.05)}
#: Where on a line of sight a "sight" obstacle is drawn, as a fraction of the way from the
#: camera to the mark: near the camera path, whose view it cuts across. (Midway, an obstacle's
#: shadows from the 11 marks join into a wall as wide as the target's spread.)
SIGHT_FRACTION = (0.1, 0.3)
#: The links an "arm" obstacle is drawn near.
NEAR_LINKS = ("forearm_link", "wrist_1_link", "wrist_2_link")
#: The obstacles' stream: default_rng([seed, trial, OBSTACLE_STREAM]).
OBSTACLE_STREAM = 2


class NoValidObstacle(ValueError):
    """Every draw of an obstacle was refused."""


def with_drawn_obstacles(scenario: Scenario, seed: int, trial: int, count: int,
                         max_attempts: int = 200) -> tuple[Scenario, list[str]]:
    """(the scenario with ``count`` drawn obstacles in its workcell, each one's placement
    "sight" or "arm"); see the module docstring. Raises NoValidObstacle."""
    if count == 0:
        return scenario, []
    rng = np.random.default_rng([seed, trial, OBSTACLE_STREAM])
    kin = ArmKinematics(scenario.robot.X_WBase.X())
    X_WT = scenario.X_WT()
    X_WC_i, X_WC_d = X_WT @ scenario.X_TC_initial(), X_WT @ scenario.X_TD()
    initial, desired = solve_task_poses(kin, scenario.robot, X_WC_i, X_WC_d)
    if not (initial.ok and desired.ok):
        return scenario, []  # the run itself says the pose is unreachable
    q = (initial.q, desired.q)
    p_WM = scenario.p_TM() @ X_WT[:3, :3].T + X_WT[:3, 3]
    placements = []
    for k in range(count):
        for _ in range(max_attempts):
            where = "sight" if rng.random() < 0.5 else "arm"
            obstacle = _draw(rng, f"drawn_{k + 1}", where, X_WC_i, X_WC_d, p_WM, kin, q)
            candidate = _valid(scenario, obstacle, q)
            if candidate is not None:
                scenario = candidate
                placements.append(where)
                break
        else:
            raise NoValidObstacle(f"no valid obstacle {k + 1} in {max_attempts} draws")
    return scenario, placements


def _draw(rng, name, where, X_WC_i, X_WC_d, p_WM, kin, q) -> dict:
    shape = ("box", "cylinder", "sphere")[rng.integers(3)]
    obstacle = {"name": name, "shape": shape}
    if shape == "sphere":
        obstacle["radius_m"] = float(rng.uniform(*SIZES_M["sphere"]))
        size = obstacle["radius_m"]
    elif shape == "cylinder":
        obstacle["radius_m"] = float(rng.uniform(*SIZES_M["cylinder_radius"]))
        obstacle["length_m"] = float(rng.uniform(*SIZES_M["cylinder_length"]))
        size = max(obstacle["radius_m"], obstacle["length_m"] / 2)
    else:
        obstacle["size_m"] = [float(x) for x in rng.uniform(*SIZES_M["box"], size=3)]
        size = 0.5 * float(np.linalg.norm(obstacle["size_m"]))
    lam = rng.uniform(0.15, 0.85)
    if where == "sight":
        p_C = (1 - lam) * X_WC_i[:3, 3] + lam * X_WC_d[:3, 3]
        centre = p_C + rng.uniform(*SIGHT_FRACTION) * (p_WM[rng.integers(len(p_WM))] - p_C)
    else:
        joints = (1 - lam) * q[0] + lam * q[1]
        link = NEAR_LINKS[rng.integers(len(NEAR_LINKS))]
        direction = rng.normal(size=3)
        centre = kin.body_origins(joints, (link,))[0] + (
            size + rng.uniform(0.0, 0.06)) * direction / np.linalg.norm(direction)
    obstacle["X_WO"] = {"translation_m": [float(x) for x in centre],
                        "thetau_rad": [float(x) for x in random_thetau(rng)]}
    return obstacle


def _valid(scenario: Scenario, obstacle: dict, q) -> Scenario | None:
    """The scenario with the obstacle added, or None when the draw is refused."""
    cell = scenario.workcell
    try:
        candidate = with_overrides(scenario, **{"workcell.obstacles": [
            *(_as_data(o) for o in cell.obstacles), obstacle]})
    except ValueError:  # it intersects the target
        return None
    truth = TrueCamera(candidate)
    for X_TC in (candidate.X_TC_initial(), candidate.X_TD()):
        if truth.view(X_TC).hidden.any():
            return None
    checker = collision_checker(candidate, cell.planning_clearance_m)
    if not all(checker.CheckConfigCollisionFree(q_k) for q_k in q):
        return None
    return candidate


def _as_data(obstacle) -> dict:
    from ..scenario.typed_yaml import to_data
    return to_data(obstacle)
