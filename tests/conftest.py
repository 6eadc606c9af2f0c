"""Fixtures shared by the test files."""

import signal

import pytest

from ivs_drake.scenario import load_scenario

# A suite started in the background by a non-interactive shell (`pytest &`, nohup) inherits
# SIGINT ignored, and so would every command the Ctrl-C tests start and interrupt. Python's
# own handler here is reset to the default in those children, which then see Ctrl-C.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def paper():
    """The built-in `paper` scenario (frozen data: safe to share)."""
    return load_scenario("paper")
