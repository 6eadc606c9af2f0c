"""A planned camera path mapped to a joint path (docs/method.md sec. 5, "Joint space").

The camera poses X_WC_k are solved one after the other by :mod:`.numeric_ik`, each from the
previous solution, and checked against the joint limits and branch switches; the first
failure gives the path's status (:data:`PATH_STATUSES`).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from ..core._checks import as_finite_array, check_rigid_poses
from .numeric_ik import _ik_options, _limits, _solve_ik

PATH_STATUSES = ("ok", "unreachable", "joint_limit")


def joint_path(plant, plant_context, frame_C, X_WC_path, q_start, *, tol_m, tol_rad, max_iters,
               limit_margin_rad, max_joint_step_rad, q_min=None, q_max=None,
               follow_tol_m=0.0, follow_tol_rad=0.0):
    """Joint path q_path (N, n_q) following the camera poses X_WC_path (N, 4, 4) (sec. 5).

    Each pose is solved by solve_ik (limits [q_min, q_max], default the plant's), seeded
    with the previous solution (q_start for the first pose). A pose whose iterations end
    within (follow_tol_m, follow_tol_rad) of it without reaching (tol_m, tol_rad), as near a
    singularity where the damped steps crawl, counts as followed: the servo's image feedback
    absorbs such residuals. Status, at the first failure:
      "unreachable": a pose not reached within the follow tolerance even without limits,
          or a jump max_i |q_k,i - q_k-1,i| > max_joint_step_rad (a branch switch);
      "joint_limit": a pose reached only by crossing a limit, or a joint within
          limit_margin_rad of a limit;
      "ok" otherwise. On failure q_path holds the poses solved before it (fewer than N rows).

    Every argument is checked once, before the first pose (ValueError naming it); the poses
    are then solved by the unchecked kernel of solve_ik.

    Returns (q_path, status, message).
    """
    X_path = as_finite_array(X_WC_path, "X_WC_path", (None, 4, 4))
    check_rigid_poses(X_path, "X_WC_path")
    return _joint_paths(plant, plant_context, frame_C, X_path[None], *_path_arguments(
        plant, q_start, q_min, q_max, tol_m, tol_rad, max_iters, limit_margin_rad,
        max_joint_step_rad, follow_tol_m, follow_tol_rad))[0]


def joint_paths(plant, plant_context, frame_C, X_WC_paths, q_start, *, tol_m, tol_rad,
                max_iters, limit_margin_rad, max_joint_step_rad, q_min=None, q_max=None,
                follow_tol_m=0.0, follow_tol_rad=0.0, guesses=None) -> list:
    """:func:`joint_path` for K paths of N poses each, X_WC_paths (K, N, 4, 4), all from
    q_start (n_q,), with joint_path's options: a list of K (q_path, status, message), each
    bit for bit what joint_path gives for its path. The paths advance pose by pose
    together, their IK problems in lockstep (:func:`_solve_ik`: one damped least-squares
    call per iteration for them all); a path drops out at its first failure. ValueError
    naming a bad argument.

    guesses: optional (K, N, n_q) joints near each pose's solution (e.g. the closed-form
    IK's on the start's branch; NaN rows: none). A guess within max_joint_step_rad of the
    previous pose's joints (each joint moved by whole turns to the value nearest them)
    seeds that pose's IK instead of them: an exact guess is accepted at once, without a
    step (the verdicts are then those of the previous-pose seed to the IK tolerance)."""
    X = as_finite_array(X_WC_paths, "X_WC_paths", (None, None, 4, 4))
    check_rigid_poses(X, "X_WC_paths")
    if guesses is not None:
        guesses = np.asarray(guesses, dtype=float)
        if guesses.shape != X.shape[:2] + (plant.num_positions(),):
            raise ValueError(f"guesses must be {X.shape[:2] + (plant.num_positions(),)}, "
                             f"got {guesses.shape}")
    return _joint_paths(plant, plant_context, frame_C, X, *_path_arguments(
        plant, q_start, q_min, q_max, tol_m, tol_rad, max_iters, limit_margin_rad,
        max_joint_step_rad, follow_tol_m, follow_tol_rad), guesses)


def _path_arguments(plant, q_start, q_min, q_max, tol_m, tol_rad, max_iters, limit_margin_rad,
                    max_joint_step_rad, follow_tol_m, follow_tol_rad) -> tuple:
    """joint_path's arguments checked: (q_start, lo, hi, ik options, limit_margin_rad,
    max_joint_step_rad, (follow_m, follow_rad)), as :func:`_joint_paths` takes them."""
    lo, hi = _limits(plant, q_min, q_max)
    q0 = as_finite_array(q_start, "q_start", (plant.num_positions(),))
    ik = _ik_options(tol_m, tol_rad, max_iters)
    if not limit_margin_rad >= 0 or not max_joint_step_rad > 0:
        raise ValueError(f"need limit_margin_rad >= 0 and max_joint_step_rad > 0, got "
                         f"{limit_margin_rad}, {max_joint_step_rad}")
    follow = (max(follow_tol_m, tol_m), max(follow_tol_rad, tol_rad))
    return q0, lo, hi, ik, limit_margin_rad, max_joint_step_rad, follow


def _joint_paths(plant, ctx, frame_C, X, q0, lo, hi, ik, limit_margin_rad, max_joint_step_rad,
                 follow, guesses=None) -> list:
    """:func:`joint_paths` unchecked: X (K, N, 4, 4) rigid, the rest as _path_arguments
    gives it (q0 (n_q,), or (K, n_q): path j from q0[j]), guesses (K, N, n_q) or None."""
    n = q0.shape[-1]
    q_prev = np.repeat(q0[None], len(X), axis=0) if q0.ndim == 1 else np.array(q0, float)
    solved = [[] for _ in X]
    outcome = [None] * len(X)
    for k in range(X.shape[1]):
        active = [j for j, done in enumerate(outcome) if done is None]
        if not active:
            break
        targets = [RigidTransform(X[j, k]) for j in active]
        seeds = q_prev[active]
        if guesses is not None:
            guess = seeds + (guesses[active, k] - seeds + np.pi) % (2 * np.pi) - np.pi
            near = np.abs(guess - seeds).max(axis=1) <= max_joint_step_rad  # False: NaN
            seeds[near] = guess[near]
        Q, ok, errors = _solve_ik(plant, ctx, frame_C, targets, seeds, lo, hi, **ik)
        for i, j in enumerate(active):
            status, message = _path_step(plant, ctx, frame_C, targets[i], Q[i], ok[i],
                                         errors[i], q_prev[j], lo, hi, ik, limit_margin_rad,
                                         max_joint_step_rad, follow)
            if status != "ok":
                outcome[j] = (np.array(solved[j]).reshape(-1, n), status, f"pose {k}: {message}")
            else:
                solved[j].append(message)
                q_prev[j] = message
    return [done if done is not None else (np.array(q_path), "ok", f"{len(q_path)} poses reached")
            for done, q_path in zip(outcome, solved)]


def _path_step(plant, ctx, frame_C, X_WC: RigidTransform, q, ok, err, q_prev, lo, hi, ik,
               limit_margin_rad, max_joint_step_rad, follow):
    """The verdict on one pose of a joint path, solved at q (ok, err) from q_prev:
    ("ok", q) or (status, reason)."""
    ok = ok or (err.position_m <= follow[0] and err.rotation_rad <= follow[1])
    if not ok:
        free = np.full(len(q_prev), np.inf)
        if _solve_ik(plant, ctx, frame_C, [X_WC], q_prev[None], -free, free, **ik)[1][0]:
            return "joint_limit", "reachable only beyond the joint limits"
        return "unreachable", (f"not reached (error {err.position_m:.3g} m, "
                               f"{err.rotation_rad:.3g} rad after {err.iterations} iterations)")
    jump = np.abs(q - q_prev)
    if jump.max() > max_joint_step_rad:
        i = int(jump.argmax())
        return "unreachable", (f"joint {i} jumps {jump[i]:.3g} rad > {max_joint_step_rad} "
                               "(branch switch)")
    margin = np.minimum(q - lo, hi - q)
    if margin.min() < limit_margin_rad:
        i = int(margin.argmin())
        return "joint_limit", (f"joint {i} at q = {q[i]:.4g} rad is {margin[i]:.3g} rad from "
                               f"its limit [{lo[i]:.4g}, {hi[i]:.4g}] (margin "
                               f"{limit_margin_rad})")
    return "ok", q
