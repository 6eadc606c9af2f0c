"""The joint-path check's closed-form guesses: the same verdicts and joints as the damped
least squares seeded with the previous pose's joints, against forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from ivs_drake.drake.arm import ArmKinematics
from ivs_drake.drake.joint_path_check import closed_form_guesses
from ivs_drake.drake.kinematics import camera_pose, joint_paths

Q0 = np.array([0.3, -1.2, 1.4, -1.5, 1.2, 0.4])
OPTIONS = {"tol_m": 1e-9, "tol_rad": 1e-9, "max_iters": 50, "limit_margin_rad": 0.3,
           "max_joint_step_rad": 0.3, "follow_tol_m": 1e-3, "follow_tol_rad": 1e-3}


@pytest.fixture(scope="module")
def kin():
    return ArmKinematics()


def fk(kin, q) -> np.ndarray:
    kin.plant.SetPositions(kin.context, q)
    return camera_pose(kin.plant, kin.context, kin.frame_C)


def line_paths(kin, deltas_m, n) -> np.ndarray:
    """(K, N, 4, 4) camera poses translating by each delta (m, world) from FK(Q0)."""
    X0 = fk(kin, Q0)
    X = np.repeat(np.repeat(X0[None, None], len(deltas_m), axis=0), n, axis=1)
    X[..., :3, 3] += np.linspace(0, 1, n)[None, :, None] * np.asarray(deltas_m)[:, None]
    return X


def solve(kin, X, guesses=None, **options):
    return joint_paths(kin.plant, kin.context, kin.frame_C, X, Q0, guesses=guesses,
                       **{**OPTIONS, **options})


def test_guessed_paths_reach_every_pose_with_the_verdicts_of_the_iterations(kin):
    """Paths that succeed, leave the workspace, come near a tight limit: with the
    closed-form guesses, the same statuses and pose counts, each solved pose at its target
    by forward kinematics, the joints those of the iterations to the IK tolerance."""
    X = line_paths(kin, [[0.1, -0.1, 0.05], [1.5, 0.0, 0.0], [0.0, 0.2, -0.1]], 16)
    guesses = closed_form_guesses(kin, X, Q0)
    assert np.isfinite(guesses).all(axis=-1).sum() > 16  # the guesses are used
    limits = {"q_min": Q0 - 0.6, "q_max": Q0 + 0.6}
    plain, guessed = solve(kin, X, **limits), solve(kin, X, guesses, **limits)
    assert len({status for _, status, _ in plain}) >= 2  # mixed outcomes
    for k, ((q_a, status_a, _), (q_b, status_b, _)) in enumerate(zip(plain, guessed)):
        assert status_a == status_b and len(q_a) == len(q_b)
        for n, q in enumerate(q_b):
            X_q = fk(kin, q)
            assert np.abs(X_q[:3, 3] - X[k, n, :3, 3]).max() < 1e-9
            assert np.abs(X_q[:3, :3] - X[k, n, :3, :3]).max() < 1e-9
        if len(q_a):
            assert np.abs(q_a - q_b).max() < 1e-6


def test_guesses_beyond_a_joint_step_are_not_used(kin):
    """A guess farther than max_joint_step_rad from the previous pose's joints is left
    out: the path is bit for bit the one without guesses."""
    X = line_paths(kin, [[0.1, -0.1, 0.05]], 8)
    far = np.tile(Q0 + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0]), (1, 8, 1))
    (q_a, status_a, message_a), = solve(kin, X)
    (q_b, status_b, message_b), = solve(kin, X, far)
    assert (status_a, message_a) == (status_b, message_b) == ("ok", "8 poses reached")
    assert np.array_equal(q_a, q_b)


def test_guesses_of_the_wrong_shape_are_refused(kin):
    X = line_paths(kin, [[0.1, 0.0, 0.0]], 4)
    with pytest.raises(ValueError, match="guesses must be"):
        solve(kin, X, np.zeros((1, 3, 6)))


def test_closed_form_guesses_leave_out_poses_near_a_singularity(kin):
    """Near the wrist singularity (q5 = 0) the damped least squares crawl: no guess there;
    away from it the guess is the pose's exact joints on Q0's branch."""
    q_singular = Q0.copy()
    q_singular[4] = 1e-3
    X = np.array([[fk(kin, Q0), fk(kin, q_singular)]])
    guesses = closed_form_guesses(kin, X, Q0)
    assert np.allclose(guesses[0, 0], Q0, atol=1e-9)
    assert np.isnan(guesses[0, 1]).all()
