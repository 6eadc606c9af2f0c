"""Fixtures shared by the test files."""

import os
import shutil
import signal
import subprocess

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


@pytest.fixture(scope="session")
def x_display():
    """An X display for the gl renderer (RenderEngineGl): $DISPLAY when set, else a virtual
    one (Xvfb) started for the session and named in DISPLAY. Without either the test is
    skipped, and fails under CI=true (.ci/run must install the Debian package `xvfb`)."""
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        reason = "no X display for the gl renderer (DISPLAY unset, Xvfb not found)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{reason}: CI must install xvfb (.ci/run)")
        pytest.skip(reason)
    read, write = os.pipe()  # Xvfb writes the display number it took there
    command = [xvfb, "-displayfd", str(write), "-nolisten", "tcp", "-screen", "0",
               "1024x768x24"]
    if setpriv := shutil.which("setpriv"):  # util-linux: SIGTERM it when this process ends
        command = [setpriv, "--pdeathsig", "TERM", *command]
    server = subprocess.Popen(command, pass_fds=(write,), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        server.kill()
        pytest.fail(f"Xvfb did not start (exit code {server.wait()})")
    os.environ["DISPLAY"] = f":{number}"
    # The server is not stopped here: Drake keeps its X connection until the process exits,
    # and Xlib ends a process whose server goes away (exit code 1). setpriv's parent-death
    # signal stops it when this process ends.
    yield os.environ["DISPLAY"]
    os.environ.pop("DISPLAY", None)
