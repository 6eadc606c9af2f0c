"""The one scalar rule (in_range) and its messages, against hand-written cases."""

import math

import numpy as np
import pytest

from ivs_drake.core._checks import check_positive_scalar, check_scalar, in_range, interval_text


@pytest.mark.parametrize(("value", "expected"), [
    (1, True), (np.int64(3), True), (np.float32(0.5), True), (0, False), (-1e-300, False),
    (math.inf, False), (math.nan, False), (True, False), ("1", False), (None, False),
    (10**400, False),
])
def test_in_range_is_a_finite_real_number_above_zero(value, expected):
    assert in_range(value, 0, low_open=True) is expected


def test_in_range_closed_and_open_ends():
    assert in_range(0, 0) and not in_range(0, 0, low_open=True)
    assert in_range(255, 0, 255) and not in_range(255, 0, 255, high_open=True)
    assert not in_range(255.5, 0, 255)


def test_bounds_in_messages():
    assert interval_text(0, low_open=True) == "> 0"
    assert interval_text(0.01, 10.0) == ">= 0.01 and <= 10.0"
    assert interval_text(high=255, high_open=True) == "< 255"
    with pytest.raises(ValueError, match=r"^threshold must be finite and >= 0 and < 255, "
                                         r"got 255.0$"):
        check_scalar(255, "threshold", 0, 255, high_open=True)
    with pytest.raises(ValueError, match=r"^d must be finite and > 0, got nan$"):
        check_positive_scalar(math.nan, "d")
    with pytest.raises(ValueError, match=r"^d must be a number, got 'x'$"):
        check_positive_scalar("x", "d")
    assert check_positive_scalar(0, "d", allow_zero=True) == 0.0
    assert check_scalar("2.5", "d", 0) == 2.5  # anything float() takes
