"""theta*u <-> R round trips, edge cases at 0 and pi, and L_w against finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ivs_drake.core._checks import check_rotation
from ivs_drake.core.rotation import (
    L_w,
    L_w_inv,
    L_w_inv_unchecked,
    rotation_from_thetau,
    rotation_from_thetau_unchecked,
    rotations_one_by_one,
    skew,
    thetau_from_rotation,
)


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


unit_axis = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=300, deadline=None)
@given(axis=unit_axis, theta=st.floats(0.0, np.pi))
def test_round_trip_thetau(axis, theta):
    u = np.asarray(axis) / np.linalg.norm(axis)
    R = rotation_from_thetau(theta * u)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    back = thetau_from_rotation(R)
    # At theta = pi, u and -u are the same rotation.
    np.testing.assert_allclose(rotation_from_thetau(back), R, atol=1e-10)
    assert 0.0 <= np.linalg.norm(back) <= np.pi + 1e-12
    if theta < np.pi - 1e-6:
        np.testing.assert_allclose(back, theta * u, atol=1e-8)


def test_round_trip_random_matrices():
    rng = np.random.default_rng(0)
    for _ in range(300):
        R = random_rotation(rng)
        np.testing.assert_allclose(rotation_from_thetau(thetau_from_rotation(R)), R, atol=1e-12)


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-8, 1e-4, np.pi - 1e-9, np.pi - 1e-5, np.pi])
def test_edge_angles(theta):
    u = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    R = rotation_from_thetau(theta * u)
    back = thetau_from_rotation(R)
    assert abs(np.linalg.norm(back) - theta) < 1e-7
    np.testing.assert_allclose(rotation_from_thetau(back), R, atol=1e-12)


def test_rodrigues_against_series():
    """exp([w]x) from its truncated power series (independent of Rodrigues' formula)."""
    w = np.array([0.3, -0.7, 1.1])
    W = skew(w)
    expm = np.eye(3)
    term = np.eye(3)
    for k in range(1, 40):
        term = term @ W / k
        expm = expm + term
    np.testing.assert_allclose(rotation_from_thetau(w), expm, atol=1e-13)


def test_L_w_finite_differences():
    """d(theta u)/dt = L_w w for dR/dt = R [w]x, and L_w_inv its inverse."""
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(200):
        axis = rng.normal(size=3)
        tu = axis / np.linalg.norm(axis) * rng.uniform(0.0, np.pi - 0.05)
        w = rng.normal(size=3)
        R = rotation_from_thetau(tu)
        plus = thetau_from_rotation(R @ rotation_from_thetau(h * w))
        minus = thetau_from_rotation(R @ rotation_from_thetau(-h * w))
        np.testing.assert_allclose((plus - minus) / (2 * h), L_w(tu) @ w, atol=1e-6)
        np.testing.assert_allclose(L_w_inv(tu) @ L_w(tu), np.eye(3), atol=1e-12)


ANGLES = [0.0, 1e-12, 1e-8, 1e-4, 9.99e-4, 1e-3, 1.001e-3, 0.5, 2.0, np.pi, 4.0, 2 * np.pi - 0.1]


def test_one_vector_and_batch_kernels_agree_at_every_angle():
    """The unchecked kernels' scalar path (one vector) and array path (a batch), on both
    sides of the switch to the Taylor series, against exp by its series and L_w's inverse."""
    rng = np.random.default_rng(2)
    axes = rng.normal(size=(len(ANGLES), 3))
    thetau = np.asarray(ANGLES)[:, None] * axes / np.linalg.norm(axes, axis=1, keepdims=True)
    R_batch, J_batch = rotation_from_thetau_unchecked(thetau), L_w_inv_unchecked(thetau)
    assert R_batch.shape == J_batch.shape == (len(ANGLES), 3, 3)
    np.testing.assert_allclose(rotation_from_thetau_unchecked(thetau.reshape(3, 4, 3)),
                               R_batch.reshape(3, 4, 3, 3), rtol=0, atol=0)
    for k, tu in enumerate(thetau):
        R, J = rotation_from_thetau(tu), L_w_inv(tu)
        np.testing.assert_allclose(R_batch[k], R, rtol=0, atol=1e-15)
        np.testing.assert_allclose(J_batch[k], J, rtol=0, atol=1e-15)
        W, term, expm = skew(tu), np.eye(3), np.eye(3)
        for n in range(1, 60):
            term = term @ W / n
            expm = expm + term
        np.testing.assert_allclose(R, expm, rtol=0, atol=1e-13)
        if ANGLES[k] < np.pi:  # L_w is singular at 2 pi
            np.testing.assert_allclose(J @ L_w(tu), np.eye(3), rtol=0, atol=1e-12)


def test_rotations_one_by_one_are_each_vectors_own_bit_for_bit():
    """rotations_one_by_one gives each row of a batch the rotation of that vector alone, to
    the last bit (the batch kernel differs from it there now and then), at angles from 1e-6
    to 6 pi on both sides of the switch to the series, and the exponential of [w]_x."""
    rng = np.random.default_rng(8)
    scales = rng.choice([1e-6, 1e-4, 1e-3, 1.2e-3, 0.1, 1.0, 3.0, 6 * np.pi], size=(20000, 1))
    thetau = scales * rng.normal(size=(20000, 3))
    batch = rotations_one_by_one(thetau)
    alone = np.array([rotation_from_thetau_unchecked(tu) for tu in thetau])
    assert batch.tobytes() == alone.tobytes()
    assert (rotation_from_thetau_unchecked(thetau) != alone).any()  # not the batch kernel's
    moderate = np.flatnonzero(np.linalg.norm(thetau, axis=1) < 4.0)[:50]  # the series holds
    for tu, R in zip(thetau[moderate], batch[moderate]):
        W, term, expm = skew(tu), np.eye(3), np.eye(3)
        for n in range(1, 80):
            term = term @ W / n
            expm = expm + term
        np.testing.assert_allclose(R, expm, rtol=0, atol=1e-13)
    assert rotations_one_by_one(np.zeros((0, 3))).shape == (0, 3, 3)


def test_check_rotation_has_np_allclose_tolerances():
    """check_rotation accepts R exactly when R^T R is np.allclose to I (atol 1e-6, rtol
    1e-5) and det(R) > 0: its tolerances written out."""
    rng = np.random.default_rng(3)
    accepted = rejected = 0
    for _ in range(400):
        R = random_rotation(rng) + rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-9, -4)
        if rng.uniform() < 0.2:
            R = -R
        expected = np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0
        try:
            check_rotation(R)
            assert expected
            accepted += 1
        except ValueError:
            assert not expected
            rejected += 1
    assert accepted > 50 and rejected > 50


def test_bad_input():
    with pytest.raises(ValueError, match="not a rotation"):
        thetau_from_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="shape"):
        thetau_from_rotation(np.eye(4))
    with pytest.raises(ValueError, match="NaN"):
        rotation_from_thetau([np.nan, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        L_w([1.0, 2.0])
