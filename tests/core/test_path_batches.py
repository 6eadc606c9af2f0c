"""Several paths in one array (core.path_batches): which rows of a subset begin a path, and a
robot's test asked several paths at once or one at a time, with the same answers."""

import itertools

import numpy as np

from ivs_drake.core.path_batches import robot_test, starts_among


def test_the_paths_among_a_subset_of_rows():
    starts = [0, 3, 4, 8]  # paths of rows 0-2, 3, 4-7, 8-9
    rows = np.array([1, 2, 5, 6, 9])  # path 3 (row 3) has no row left
    assert starts_among(rows, starts).tolist() == [0, 2, 4]
    assert starts_among(np.arange(10), starts).tolist() == starts
    assert starts_among(np.array([], dtype=int), starts).tolist() == []


def test_a_test_asked_one_path_at_a_time_or_all_at_once_answers_alike():
    """A path's last row is refused when the path is longer than two rows: an answer that
    depends on which rows form a path, as a thinned test's does."""
    asked = []

    def per_path(Y, Y_start):
        asked.append(len(Y))
        ok = np.ones(len(Y), dtype=bool)
        ok[-1] = len(Y) <= 2
        return ok

    def several(Y, Y_start, starts=None):
        bounds = np.append([0] if starts is None else starts, len(Y))
        return np.concatenate([per_path(Y[a:b], Y_start)
                               for a, b in itertools.pairwise(bounds)])

    Y, starts = np.zeros((10, 6)), np.array([0, 3, 4, 8])
    one_at_a_time, at_once = robot_test(per_path, "start"), robot_test(several, "start")
    answer = one_at_a_time(Y, starts)
    assert asked == [3, 1, 4, 2]  # each path asked alone
    np.testing.assert_array_equal(answer, [1, 1, 0, 1, 1, 1, 1, 0, 1, 1])
    np.testing.assert_array_equal(at_once(Y, starts), answer)
    asked.clear()
    np.testing.assert_array_equal(one_at_a_time(Y), [1] * 9 + [0])  # one path of 10 rows
    assert asked == [10]
