"""A signal that an extension swallows is still the command's interrupt: a SIGTERM that
lands while pybind11 converts a call's arguments comes out as a TypeError that names no
interrupt (no cause, no context), yet the command must stop as interrupted (exit 143),
never report the TypeError."""

import os
import signal
import time

from ivs_drake.interrupts import Interrupted, interrupt_in, signals_interrupt


def test_an_error_after_a_received_signal_is_that_signals_interrupt():
    with signals_interrupt():  # clean, whatever an earlier command in this process received
        assert interrupt_in(TypeError("no signal yet")) is None
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except Interrupted:
            pass
        swallowed = TypeError("incompatible function arguments")  # no cause, no context
        found = interrupt_in(swallowed)
    assert isinstance(found, Interrupted) and found.signum == signal.SIGTERM
    with signals_interrupt():  # a new command's context starts clean
        assert interrupt_in(TypeError("no signal in this one")) is None
