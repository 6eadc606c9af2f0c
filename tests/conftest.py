"""Fixtures shared by the test files."""

import pytest

from ivs_drake.scenario import load_scenario


@pytest.fixture(scope="session")
def paper():
    """The built-in `paper` scenario (frozen data: safe to share)."""
    return load_scenario("paper")
