"""Rigid transforms as (4, 4) arrays, the exact motion of a camera under a twist, and the
camera poses of the planner's configurations Y = [t; theta*u].

Monogram notation: X_AB is the pose of frame B in frame A; X_AC = X_AB @ X_BC.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import as_finite_array, check_rotation
from .rotation import L_w_inv_unchecked, rotation_from_thetau, rotation_from_thetau_unchecked


def make_pose(R_AB, p_AB) -> np.ndarray:
    """X_AB (4, 4) from R_AB (3, 3) and p_AB (3,)."""
    return pose_unchecked(check_rotation(R_AB, "R_AB"), as_finite_array(p_AB, "p_AB", (3,)))


def pose_unchecked(R_AB: np.ndarray, p_AB: np.ndarray) -> np.ndarray:
    """:func:`make_pose` without validation: for rotations produced by the code itself
    (e.g. by :func:`~.rotation.rotation_from_thetau_unchecked`) in inner loops."""
    X = np.eye(4)
    X[:3, :3] = R_AB
    X[:3, 3] = p_AB
    return X


def invert_pose(X_AB) -> np.ndarray:
    """X_BA = X_AB^-1."""
    R, p = X_AB[:3, :3], X_AB[:3, 3]
    return make_pose(R.T, -R.T @ p)


def transform_points(X_AB, p_BQ) -> np.ndarray:
    """Points (n, 3) expressed in B -> expressed in A."""
    return np.asarray(p_BQ) @ X_AB[:3, :3].T + X_AB[:3, 3]


def twist_displacement(T_c, dt_s: float) -> np.ndarray:
    """X_CC' (4, 4): where frame C ends up, in C, after moving with the constant twist
    T_c = [v; w] (expressed in C) during dt_s seconds (the SE(3) exponential).

    With W = [w dt]_x: R_CC' = exp(W) (Rodrigues) and p_CC' = V v dt, where
    V = I + (1 - cos(theta)) / theta^2 W + (theta - sin(theta)) / theta^3 W^2 is the left
    Jacobian of SO(3), equal to L_w^-1 of -w dt (:func:`~.rotation.L_w_inv_unchecked`).
    """
    T_c = as_finite_array(T_c, "T_c", (6,))
    v, w = T_c[:3] * dt_s, T_c[3:] * dt_s
    return pose_unchecked(rotation_from_thetau_unchecked(w), L_w_inv_unchecked(-w) @ v)


def look_at(p_AE, p_AT, up_A=(0.0, -1.0, 0.0), roll_rad: float = 0.0) -> np.ndarray:
    """X_AC (4, 4) of a camera at p_AE looking at p_AT (camera +z toward the target, +y as
    close as possible to ``up_A`` negated, i.e. image "down"), then rolled by roll_rad about
    its optical axis."""
    p_AE = as_finite_array(p_AE, "p_AE", (3,))
    z = as_finite_array(p_AT, "p_AT", (3,)) - p_AE
    if np.linalg.norm(z) == 0:
        raise ValueError("look_at: the eye and the target coincide")
    z = z / np.linalg.norm(z)
    x = np.cross(-np.asarray(up_A, dtype=float), z)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: up_A is parallel to the viewing direction")
    x = x / np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z]) @ rotation_from_thetau([0.0, 0.0, roll_rad])
    return make_pose(R, p_AE)


def planned_camera_poses(X_TD, Y, d_star_m: float) -> np.ndarray:
    """X_TC_k (N, 4, 4) of the planned configurations Y (N, 6) = [t; theta*u] with the
    distance d* (metres) (docs/method.md sec. 5, joint space): X_TC_k = X_TD X_DC_k, with
    R_DC_k = exp([theta*u_k]_x) and p_DC_k = d* t_k; X_TD (4, 4) the desired pose in the
    frame T (any frame: the result is in it).

    All poses at once (Rodrigues on the batch); ValueError for a Y not finite (N, 6), an
    X_TD not a finite (4, 4) pose with a rotation block, or a d_star_m not finite.
    """
    Y = as_finite_array(Y, "Y", (None, 6))
    X_TD = as_finite_array(X_TD, "X_TD", (4, 4))
    check_rotation(X_TD[:3, :3], "X_TD rotation")
    if not math.isfinite(d_star_m):
        raise ValueError(f"d_star_m must be finite, got {d_star_m}")
    X_DC = np.zeros((len(Y), 4, 4))
    X_DC[:, :3, :3] = rotation_from_thetau_unchecked(Y[:, 3:])
    X_DC[:, :3, 3] = d_star_m * Y[:, :3]
    X_DC[:, 3, 3] = 1.0
    return X_TD @ X_DC
