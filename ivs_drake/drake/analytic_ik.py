"""The arm's closed-form inverse kinematics (:mod:`ivs_drake.core.ur_ik`) with its
parameters read from the plant.

The joints are those that move the camera frame C: the plant's joints from the world to C's
body. There must be six, revolute about their joint frame's +z, with the plant's positions
q in that order, and the arm must be of the standard DH shape of the UR family
(models/ur5e.urdf, its top comment): joint k's child frame (link k) is DH frame k-1 turned by
q_k about z, and the fixed pose of joint k+1's parent frame in link k (of the flange tool0
for k = 6) is DH step k's Tz(d_k) Tx(a_k) Rx(alpha_k), i.e. the translation (a_k, 0, d_k)
and the rotation Rx(alpha_k), with the alphas, the zero a's and d's of
:mod:`ivs_drake.core.ur_ik`. DH frame 0 is joint 1's parent frame; X_W0 and the camera's pose
in the flange X_6C are read from the plant (welded: they do not depend on q).

Example::

    ik = AnalyticIK(ArmKinematics(X_WBase))
    Q, valid = ik.solve(X_WC)                               # (N, 8, 6), (N, 8)
    q, ok = ik.solve_branch(X_WC, q_ref, limit_margin_rad=0.1)   # (N, 6), (N,)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.multibody.tree import JointIndex

from ..core.ur_ik import URInverseKinematics
from .arm import ArmKinematics, tool_frame

#: DH step k's alpha_k (rad) on a UR-type arm, k = 1..6.
UR_ALPHAS_RAD = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)

#: The DH offsets that are 0 on a UR-type arm: (field of :class:`DHStep`, step k).
UR_ZERO_OFFSETS = (("a", 1), ("d", 2), ("d", 3), ("a", 4), ("a", 5), ("a", 6))

#: Tolerance (m, rad) of the DH shape read from the plant.
DH_TOL = 1e-9


class DHStep(NamedTuple):
    """A standard DH step Tz(d) Tx(a) Rx(alpha): a, d (m), alpha (rad)."""

    a: float
    d: float
    alpha: float


class AnalyticIK(URInverseKinematics):
    """The closed-form inverse kinematics of the arm of ``kin`` (its plant, arm, context,
    frame_C are read; the context's positions do not matter): :class:`URInverseKinematics`
    with the plant's DH parameters, base pose, camera mount and joint limits.

    ValueError, saying why, when the arm is not of the UR family's DH shape (module
    docstring).
    """

    def __init__(self, kin: ArmKinematics):
        plant, context = kin.plant, kin.context
        joints = _camera_joints(plant, kin.frame_C)
        tool0 = tool_frame(plant, kin.arm)
        after = [joint.frame_on_parent() for joint in joints[1:]] + [tool0]
        steps = [_dh_step(plant.CalcRelativeTransform(context, joint.frame_on_child(),
                                                      frame).GetAsMatrix4(),
                          f"{joint.name()} to {frame.name()}")
                 for joint, frame in zip(joints, after)]
        _check_ur_shape(steps)
        super().__init__(
            d1_m=steps[0].d, a2_m=steps[1].a, a3_m=steps[2].a, d4_m=steps[3].d,
            d5_m=steps[4].d, d6_m=steps[5].d,
            X_W0=plant.CalcRelativeTransform(context, plant.world_frame(),
                                             joints[0].frame_on_parent()).GetAsMatrix4(),
            X_6C=plant.CalcRelativeTransform(context, tool0, kin.frame_C).GetAsMatrix4(),
            q_min=[joint.position_lower_limits()[0] for joint in joints],
            q_max=[joint.position_upper_limits()[0] for joint in joints])


def _camera_joints(plant, frame_C) -> list:
    """The six revolute joints from the world to frame_C's body, in chain order (the
    plant's position order); ValueError otherwise."""
    by_child = {}
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        by_child[joint.child_body().index()] = joint
    path, body = [], frame_C.body()
    while body.index() != plant.world_body().index():
        if body.index() not in by_child:
            raise ValueError(f"AnalyticIK: body {body.name()} has no joint to the world")
        path.append(by_child[body.index()])
        body = path[-1].parent_body()
    moving = [joint for joint in reversed(path) if joint.num_positions() > 0]
    kinds = [joint.type_name() for joint in moving]
    if kinds != ["revolute"] * 6 or plant.num_positions() != 6:
        raise ValueError(f"AnalyticIK: the camera must be moved by six revolute joints (the "
                         f"plant's only positions), got {kinds} of {plant.num_positions()} "
                         "positions (not a UR-type arm)")
    for k, joint in enumerate(moving):
        if joint.position_start() != k:
            raise ValueError(f"AnalyticIK: {joint.name()} is joint {k + 1} of the chain but "
                             f"position {joint.position_start()} of q")
        if np.abs(joint.revolute_axis() - [0.0, 0.0, 1.0]).max() > DH_TOL:
            raise ValueError(f"AnalyticIK: {joint.name()} turns about {joint.revolute_axis()} "
                             "of its frame, not +z (not a DH joint)")
    return moving


def _dh_step(X: np.ndarray, where: str) -> DHStep:
    """(a, d, alpha) of a DH step X = Tz(d) Tx(a) Rx(alpha) (4, 4); ValueError naming
    ``where`` when X is not of that form."""
    alpha = float(np.arctan2(X[2, 1], X[1, 1]))
    c, s = np.cos(alpha), np.sin(alpha)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if abs(X[1, 3]) > DH_TOL or np.abs(X[:3, :3] - Rx).max() > DH_TOL:
        raise ValueError(f"AnalyticIK: the step from {where} is not a DH step Tz(d) Tx(a) "
                         f"Rx(alpha): translation {X[:3, 3].round(6).tolist()}, rotation "
                         f"{X[:3, :3].round(6).tolist()} (not a UR-type arm)")
    return DHStep(float(X[0, 3]), float(X[2, 3]), alpha)


def _check_ur_shape(steps) -> None:
    """ValueError when the six DH steps (DHStep) have not the UR family's alphas and zero
    offsets."""
    for k, (step, expected) in enumerate(zip(steps, UR_ALPHAS_RAD), start=1):
        if abs(np.remainder(step.alpha - expected + np.pi, 2 * np.pi) - np.pi) > DH_TOL:
            raise ValueError(f"AnalyticIK: alpha{k} = {step.alpha:.6g} rad, a UR-type arm "
                             f"has {expected:.6g}")
    for field, k in UR_ZERO_OFFSETS:
        value = getattr(steps[k - 1], field)
        if abs(value) > DH_TOL:
            raise ValueError(f"AnalyticIK: {field}{k} = {value:.6g} m, a UR-type arm has 0")
