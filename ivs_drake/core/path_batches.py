"""Several paths in one array of configurations Y (N, 6): each path's rows one after
another, ``starts`` the first row of each (a configuration alone is a path of one row).

The planners judge many segments and configurations in one batch (:mod:`.densify`,
:meth:`.path_constraints.PathConstraints.segments_ok`); a robot's test that judges a path's
rows in order is then asked each path as if alone (:func:`robot_test`), and where it thins
a path's close rows (:func:`thinned`), it judges the others by their kept neighbours
(:func:`by_neighbours`).
"""

from __future__ import annotations

import inspect
import itertools

import numpy as np


def starts_among(rows, starts) -> np.ndarray:
    """The first row of each path among the rows ``rows`` (sorted indices into rows that
    hold the paths beginning at ``starts``), as indices into ``rows``: a path with no row
    left is gone."""
    owner = np.searchsorted(np.asarray(starts), np.asarray(rows), side="right") - 1
    return np.flatnonzero(np.diff(owner, prepend=-1))


def robot_test(test, *bound):
    """The robot's test ``test(Y, *bound)`` as callable(Y, starts=None) -> (N,) bool: Y (N, 6)
    a path in order, or several paths when ``starts`` gives the first row of each (each
    judged as if asked alone). A test with a parameter ``starts`` is asked them at once
    (``test(Y, *bound, starts)``), one without it one path at a time."""
    if "starts" in inspect.signature(test).parameters:
        return lambda Y, starts=None: test(Y, *bound, starts)

    def one_path_at_a_time(Y, starts=None):
        if starts is None:
            return test(Y, *bound)
        bounds = np.append(starts, len(Y))
        return np.concatenate([np.asarray(test(Y[a:b], *bound), dtype=bool)
                               for a, b in itertools.pairwise(bounds)])

    return one_path_at_a_time


def thinned(lengths, spacing: float, starts) -> np.ndarray:
    """Indices of the rows kept of paths whose consecutive rows are ``lengths`` (N - 1,)
    apart (N >= 1 rows, the paths beginning at ``starts``): of each path the first row, the
    last, and each one ``spacing`` along it from the previous kept one."""
    first = np.zeros(len(lengths) + 1, dtype=bool)
    first[np.asarray(starts)] = True
    last = np.append(first[1:], True)
    keep, since = [], 0.0
    for k, (length, begins, ends) in enumerate(zip([0.0, *np.asarray(lengths).tolist()],
                                                   first.tolist(), last.tolist(), strict=True)):
        since = 0.0 if begins else since + length
        if begins or ends or since >= spacing:
            keep.append(k)
            since = 0.0
    return np.array(keep)


def by_neighbours(verdict_kept, keep, n: int) -> np.ndarray:
    """(n,) bool: each of n rows judged by the nearest kept rows (indices ``keep``, sorted,
    the first and the last among them) at or before and at or after it, both of whose
    verdicts (verdict_kept, one a kept row) must be True."""
    after = np.minimum(np.searchsorted(keep, np.arange(n)), len(keep) - 1)
    before = np.maximum(np.searchsorted(keep, np.arange(n), side="right") - 1, 0)
    return verdict_kept[before] & verdict_kept[after]
