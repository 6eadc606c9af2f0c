"""The camera frame's pose and Jacobian on the plant, and the two orders of a twist.

docs/method.md sec. 7: the camera twist T_c = [v; w] is the linear then angular velocity of
the camera frame C relative to the world, both expressed in C. Drake orders spatial vectors
[w; v]; the paper (and ViSP) [v; w]. The conversion is done in :func:`drake_to_paper_twist`
/ :func:`paper_to_drake_twist` (and in the Jacobian's rows, by the same swap) and nowhere
else.

Example::

    X_WC = camera_pose(plant, ctx, frame_C)                   # (4, 4)
    J = camera_jacobian(plant, ctx, frame_C)                  # (6, n_q), rows [v; w] in C
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable


def drake_to_paper_twist(V):
    """[w; v] (Drake's spatial-vector order) -> [v; w] (the paper's T_c order).

    V: (6,) vector or (6, k) matrix whose rows are in Drake's order (e.g. a Jacobian).
    """
    V = np.asarray(V, dtype=float)
    if V.shape[:1] != (6,):
        raise ValueError(f"V must have 6 rows, got shape {V.shape}")
    return _swap_halves(V)


def _swap_halves(V: np.ndarray) -> np.ndarray:
    """The rows [3:6] then [0:3] of V (6, ...): both twist conversions, unchecked."""
    return np.concatenate([V[3:], V[:3]])


def paper_to_drake_twist(T_c):
    """[v; w] (the paper's order) -> [w; v] (Drake's). Inverse of drake_to_paper_twist."""
    T_c = np.asarray(T_c, dtype=float)
    if T_c.shape[:1] != (6,):
        raise ValueError(f"T_c must have 6 rows, got shape {T_c.shape}")
    return _swap_halves(T_c)


def camera_pose(plant, plant_context, frame_C) -> np.ndarray:
    """X_WC (4, 4): pose of frame_C in the world at the context's positions."""
    return plant.CalcRelativeTransform(plant_context, plant.world_frame(), frame_C).GetAsMatrix4()


def camera_jacobian(plant, plant_context, frame_C) -> np.ndarray:
    """J_C (6, n_q) with T_c = J_C qdot, T_c = [v; w] of frame_C in the world, expressed in C.

    v is the velocity of C's origin. Taken with respect to qdot (for the arm's revolute
    joints qdot = v); n_q = plant.num_positions().
    """
    return _camera_jacobian(plant, plant_context, frame_C, plant.world_frame())


#: The point of frame C whose velocity J_C gives: C's origin (read only).
_ORIGIN = np.zeros(3)
_ORIGIN.flags.writeable = False


def _camera_jacobian(plant, plant_context, frame_C, world) -> np.ndarray:
    """:func:`camera_jacobian` with the plant's world frame given (the IK loop's form)."""
    return _swap_halves(plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kQDot, frame_C, _ORIGIN, world, frame_C))
