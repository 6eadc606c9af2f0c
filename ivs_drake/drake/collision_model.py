"""The robot's collision model of its cell: Drake's SceneGraphCollisionChecker on a
RobotDiagram of the arm, its camera and the workcell (never the target), as the planner
and the obstacle draws ask it (:mod:`.workcell_check`, :mod:`.obstacle_draws`)."""

from __future__ import annotations

import logging
from contextlib import contextmanager

from pydrake.common import Parallelism
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

from ..scenario import Scenario
from .arm import add_arm
from .workcell import add_workcell

#: The joint-space step (rad) at which the collision checker samples an edge between two
#: joint vectors of a checked path.
EDGE_STEP_RAD = 0.02


def collision_checker(scenario: Scenario, padding_m: float) -> SceneGraphCollisionChecker:
    """Drake's collision checker of the robot's model of its cell: the arm (its base at
    robot.X_WBase) with its camera, and the workcell (no target), every robot-environment
    and robot-robot pair padded by padding_m (m). One context: the planner asks in series."""
    with _quiet_drake():
        return _collision_checker(scenario, padding_m)


@contextmanager
def _quiet_drake():
    """Drake's INFO log (the checker's context allocation) kept off the run's output."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(level, logging.WARNING))
    try:
        yield
    finally:
        logger.setLevel(level)


def _collision_checker(scenario: Scenario, padding_m: float) -> SceneGraphCollisionChecker:
    builder = RobotDiagramBuilder(time_step=0.0)
    arm = add_arm(builder.plant(), scenario.robot.X_WBase.X())
    add_workcell(builder.plant(), scenario.workcell, perception=False)
    builder.plant().Finalize()
    return SceneGraphCollisionChecker(
        model=builder.Build(), robot_model_instances=[arm], edge_step_size=EDGE_STEP_RAD,
        env_collision_padding=padding_m, self_collision_padding=padding_m,
        implicit_context_parallelism=Parallelism(1))
