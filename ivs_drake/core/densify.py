"""The dense samples of paths in Y = [t; theta*u], on which their constraints are judged.

A path's straight segments (in Y) are split, round after round, until no mark's predicted
image moves more than a step (pixels) between two consecutive samples
(:class:`.path_constraints.PathConstraints` judges every constraint there). Several paths
(polylines) may be densified in one batch: each is split exactly as it would be alone, the
same samples bit for bit, in a few array operations for all of them (the potential field's
steps are checked this way, a batch at a time: :mod:`.planner`).
"""

from __future__ import annotations

import numpy as np

#: The most parts one round splits a segment into: more than an image diagonal in pixels,
#: so that only an unbounded jump is cut.
MAX_SPLITS = 1024
#: The most samples one path is given.
MAX_SAMPLES = 200_000


def densify(Y, predict_raw, step_px: float, starts=(0,), max_rounds: int = 6):
    """The polylines of Y with samples inserted until no mark moves more than step_px
    between two consecutive samples of one polyline.

    Args:
        Y: (N, 6) configurations: the polylines' rows one after another.
        predict_raw: callable(Y (M, 6)) -> (uv (M, n, 2), ...) of
            :func:`~.prediction.predict_unchecked` (its rows depend on Y's rows alone).
        step_px: the largest move of a mark between two samples (pixels).
        starts: the first row of each polyline, ascending, the first 0 (default: Y is one
            polyline); each polyline has at least one row.
        max_rounds: rounds of splitting at most.

    Returns:
        (Y_dense (M, 6), predict_raw(Y_dense), starts_dense (G,)): the first row of each
        polyline in Y_dense.

    A round splits a segment into at most MAX_SPLITS parts: where a mark crosses the
    camera's focal plane inside a segment its image jumps without bound (a jump that is not
    finite counts as 10 steps), and the samples the next rounds put around the crossing find
    its depth ratio <= 0 without splitting the segment to the pixel. A polyline stops being
    split when no segment of it needs a split, or when a round would give it more than
    MAX_SAMPLES samples (that round is not made), or after max_rounds.
    """
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    starts = np.asarray(starts, dtype=int)
    active = np.ones(len(starts), dtype=bool)
    for _ in range(max_rounds):
        raw = predict_raw(Y)
        owner = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(Y))))[:-1]
        inner = np.ones(len(owner), dtype=bool)  # segment k (rows k, k + 1) in one polyline
        inner[starts[1:] - 1] = False
        jump = np.linalg.norm(np.diff(raw[0], axis=0), axis=2).max(axis=1)
        jump = np.where(np.isfinite(jump), jump, 10 * step_px)
        splits = np.clip(np.ceil(np.minimum(jump / step_px, MAX_SPLITS)), 1, MAX_SPLITS
                         ).astype(int)
        splits[~inner] = 1
        most = np.zeros(len(starts), dtype=int)
        np.maximum.at(most, owner[inner], splits[inner])
        total = np.bincount(owner[inner], weights=splits[inner], minlength=len(starts))
        active &= (most > 1) & (total <= MAX_SAMPLES)
        if not active.any():
            return Y, raw, starts
        split = inner & active[owner]  # the segments split this round
        splits[~split] = 1
        segment = np.repeat(np.arange(len(splits)), splits)
        first = np.concatenate([[0], np.cumsum(splits)[:-1]])
        frac = (np.arange(len(segment)) - first[segment]) / splits[segment]
        dense = Y[segment] + frac[:, None] * (Y[segment + 1] - Y[segment])
        kept = ~split[segment]  # rows of the polylines not split: unchanged
        dense[kept] = Y[segment[kept]]
        starts = np.append(first, len(dense))[starts]
        Y = np.concatenate([dense, Y[-1:]])
    return Y, predict_raw(Y), starts
