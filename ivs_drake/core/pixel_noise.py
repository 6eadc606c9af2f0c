"""The camera's pixel noise: the noise of video frame k of a seed, the same in every loop.

A real camera's centroids are noisy: each measured centroid of frame k gets a Gaussian
offset of sigma ``noise_px`` (pixels) per coordinate, drawn from
``numpy.random.default_rng([noise_seed, k])`` in the rows' order. A pure function of the
seed and the frame (not of a generator's history), so the no-Drake loop, Drake's ideal
camera and its feature extractor draw the same noise for the same frame, and repeated
evaluations of a frame agree. The taught image s* (teaching by showing, before the video)
has a stream of its own, :data:`TAUGHT_FRAME`, that no video frame uses.
"""

from __future__ import annotations

import numpy as np

#: The noise stream of the taught image s*: no video frame k reaches it (a run has far
#: fewer than 2**62 frames). (default_rng(seed) draws what default_rng([seed, 0]) does.)
TAUGHT_FRAME = 2**62


def frame_noise(noise_seed: int, frame: int, rows: int, noise_px: float) -> np.ndarray:
    """(rows, 2) pixels: the noise of frame ``frame`` of ``noise_seed`` for ``rows``
    centroids, sigma ``noise_px`` per coordinate (zeros when noise_px is 0)."""
    if noise_px == 0 or rows == 0:
        return np.zeros((rows, 2))
    return np.random.default_rng([noise_seed, frame]).normal(scale=noise_px, size=(rows, 2))


def with_frame_noise(uv, noise_seed: int, frame: int, noise_px: float) -> np.ndarray:
    """The centroids uv (m, 2) (pixels) as frame ``frame`` of ``noise_seed`` measures them:
    uv + :func:`frame_noise` (uv itself when noise_px is 0; a NaN row stays NaN)."""
    if noise_px == 0 or len(uv) == 0:
        return uv
    return uv + frame_noise(noise_seed, frame, len(uv), noise_px)
