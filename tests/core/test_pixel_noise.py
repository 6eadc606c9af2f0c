"""The pixel noise of a frame and the video clock: pure functions of (seed, frame) and of
(t, T)."""

import numpy as np

from ivs_drake.core.frames import frame_index, is_frame_time
from ivs_drake.core.pixel_noise import TAUGHT_FRAME, frame_noise, with_frame_noise


def test_frame_noise_is_the_seed_and_frame_stream():
    noise = frame_noise(5, 12, 4, 0.5)
    np.testing.assert_array_equal(
        noise, np.random.default_rng([5, 12]).normal(scale=0.5, size=(4, 2)))
    np.testing.assert_array_equal(noise, frame_noise(5, 12, 4, 0.5))  # no hidden state
    assert not np.allclose(noise, frame_noise(5, 13, 4, 0.5))
    assert not np.allclose(noise[:2], frame_noise(5, TAUGHT_FRAME, 2, 0.5))
    np.testing.assert_array_equal(frame_noise(5, 12, 4, 0.0), 0.0)
    assert 0.45 < frame_noise(1, 0, 20000, 0.5).std() < 0.55


def test_with_frame_noise_keeps_nan_rows_and_noiseless_input():
    uv = np.array([[10.0, 20.0], [np.nan, np.nan]])
    noisy = with_frame_noise(uv, 2, 3, 1.0)
    np.testing.assert_allclose(noisy[0] - uv[0], frame_noise(2, 3, 2, 1.0)[0], atol=1e-12)
    assert np.isnan(noisy[1]).all()
    assert with_frame_noise(uv, 2, 3, 0.0) is uv


def test_frame_instants():
    T = 0.04
    assert [frame_index(k * T, T) for k in (0, 1, 250, 10**6)] == [0, 1, 250, 10**6]
    assert all(is_frame_time(k * T, T) for k in range(0, 10**5, 997))
    assert is_frame_time(250 * T + 1e-13, T)
    assert not is_frame_time(250 * T + 1e-9, T)  # just past frame 250: between frames
    assert not is_frame_time(0.5 * T, T)
