"""Arm kinematics for the servo loop, in one import: camera Jacobian, joint velocities, IK,
joint paths.

docs/method.md sec. 7: the camera twist T_c = [v; w] (linear then angular velocity of the camera
frame C relative to the world, both expressed in C) is mapped to joint velocities with a
damped pseudo-inverse of the camera Jacobian J_C(q), scaled to the velocity limits, with
the joint limits kept. docs/method.md sec. 5 ("Joint space"): a planned camera path X_WC_k is
mapped to a joint path by inverse kinematics and checked against the joint limits.

Each job has its module, whose names this one re-exports:

- :mod:`.camera_jacobian`: X_WC, J_C and the twist orders (Drake's [w; v], the paper's
  [v; w]: converted there and nowhere else);
- :mod:`.joint_velocities`: the damped least squares and the joint velocities, pure numpy;
- :mod:`.numeric_ik`: :func:`solve_ik` and its residual :class:`PoseError`;
- :mod:`.joint_path`: :func:`joint_path`, :func:`joint_paths` and their statuses.

Example::

    J = camera_jacobian(plant, ctx, frame_C)                  # (6, n_q), rows [v; w] in C
    qdot, info = joint_velocities(J, T_c, q, damping=0.05, sigma_threshold=0.05,
                                  qdot_max=qd_max, q_min=lo, q_max=hi,
                                  limit_margin_rad=0.1, dt_s=0.04)
"""

from .camera_jacobian import (
    camera_jacobian,
    camera_pose,
    drake_to_paper_twist,
    paper_to_drake_twist,
)
from .joint_path import PATH_STATUSES, joint_path, joint_paths
from .joint_velocities import (
    check_joint_velocity_limits,
    damped_pseudoinverse_solve,
    joint_velocities,
    joint_velocities_unchecked,
)
from .numeric_ik import (
    IK_DAMPING,
    IK_MAX_STEP_RAD,
    IK_SIGMA_THRESHOLD,
    PoseError,
    as_rigid_transform,
    solve_ik,
)

__all__ = ["IK_DAMPING", "IK_MAX_STEP_RAD", "IK_SIGMA_THRESHOLD", "PATH_STATUSES", "PoseError",
           "as_rigid_transform", "camera_jacobian", "camera_pose", "check_joint_velocity_limits",
           "damped_pseudoinverse_solve", "drake_to_paper_twist", "joint_path", "joint_paths",
           "joint_velocities", "joint_velocities_unchecked", "paper_to_drake_twist", "solve_ik"]
