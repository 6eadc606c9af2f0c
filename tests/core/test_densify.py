"""The dense samples of paths (core.densify) on the `paper` scenario's prediction: every
mark moves at most a step between two samples of a path, the samples lie on its segments,
and paths densified in one batch get, bit for bit, the samples each gets alone."""

import itertools

import numpy as np
import pytest

from ivs_drake.core.densify import densify
from ivs_drake.core.prediction import Y_of, predict_unchecked, prediction_m_star
from ivs_drake.core.reconstruction import reconstruct

STEP_PX = 2.0


@pytest.fixture(scope="module")
def predict(paper):
    K = paper.camera.intrinsics().K
    recon = reconstruct(paper.desired_image(), paper.initial_image(), K,
                        plane_idx=paper.reference_indices())
    m_star_h = prediction_m_star(recon, K)
    return Y_of(recon), lambda Y: predict_unchecked(Y, m_star_h, recon.n_star, recon.kappa,
                                                    recon.rho_star, K)


def _paths(Y0, rng):
    """Polylines (k, 6) of 1 to 4 rows near the straight path Y0 -> 0, some far off it."""
    return [Y0 * rng.uniform(0, 1) + rng.choice([0.01, 0.1, 0.4]) * rng.normal(size=(k, 6))
            for k in rng.integers(1, 5, size=12)]


def test_no_mark_moves_more_than_a_step_between_samples(predict):
    Y0, predict_raw = predict
    Y = np.linspace(Y0, np.zeros(6), 4)
    dense, raw, starts = densify(Y, predict_raw, STEP_PX)
    assert starts.tolist() == [0]
    moves = np.linalg.norm(np.diff(predict_raw(dense)[0], axis=0), axis=2)
    assert moves.max() <= STEP_PX and len(dense) > 4 * len(Y)
    np.testing.assert_array_equal(raw[0], predict_raw(dense)[0])
    # every sample on a segment of Y, the corners kept
    corners = [np.flatnonzero((dense == y).all(axis=1)) for y in Y]
    assert all(len(c) == 1 for c in corners) and np.all(np.diff(np.concatenate(corners)) > 0)
    for k, (a, b) in enumerate(itertools.pairwise(corners)):
        chord = Y[k + 1] - Y[k]
        frac = (dense[a[0]:b[0] + 1] - Y[k]) @ chord / (chord @ chord)
        np.testing.assert_allclose(Y[k] + frac[:, None] * chord, dense[a[0]:b[0] + 1],
                                   atol=1e-12)


def test_a_batch_of_paths_gets_the_samples_each_gets_alone(predict):
    Y0, predict_raw = predict
    rng = np.random.default_rng(5)
    for _ in range(5):
        paths = _paths(Y0, rng)
        alone = [densify(Y, predict_raw, STEP_PX)[0] for Y in paths]
        starts = np.cumsum([0] + [len(Y) for Y in paths[:-1]])
        dense, raw, dense_starts = densify(np.concatenate(paths), predict_raw, STEP_PX,
                                           starts=starts)
        pieces = np.split(dense, dense_starts[1:])
        assert [len(p) for p in pieces] == [len(a) for a in alone]
        for piece, own in zip(pieces, alone):
            assert piece.tobytes() == own.tobytes()
        assert raw[0].tobytes() == predict_raw(dense)[0].tobytes()
