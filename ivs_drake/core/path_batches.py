"""Several paths in one array of configurations Y (N, 6): each path's rows one after
another, ``starts`` the first row of each (a configuration alone is a path of one row).

The planners judge many segments and configurations in one batch (:mod:`.densify`,
:meth:`.path_constraints.PathConstraints.segments_ok`); a robot's test that judges a path's
rows in order (thinned where they are close) is then asked each path as if alone.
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
