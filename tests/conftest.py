"""Fixtures shared by the test files."""

import os
import shutil
import signal
import subprocess
from typing import NamedTuple

import numpy as np
import pytest

from ivs_drake.core.pose import invert_pose
from ivs_drake.core.rotation import thetau_from_rotation
from ivs_drake.scenario import load_scenario, with_overrides

# A suite started in the background by a non-interactive shell (`pytest &`, nohup) inherits
# SIGINT ignored, and so would every command the Ctrl-C tests start and interrupt. Python's
# own handler here is reset to the default in those children, which then see Ctrl-C.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def paper():
    """The built-in `paper` scenario (frozen data: safe to share)."""
    return load_scenario("paper")


#: Initial camera poses on the paper target (found by a seeded random search of look-at poses
#: around it) from which the straight camera path to the goal (in Y, placed with the true d*)
#: keeps every mark in the image and every plate seen from its front, while P1 hides one mark
#: on the way: (poses.X_TC_initial translation_m, thetau_rad, that mark's 0-based index).
PAST_P1_POSES = {
    "mark 7": ([-0.3474, 0.3742, -0.3067], [0.5921, 0.6912, -0.1606], 6),
    "mark 5": ([0.2544, 0.5096, -0.3399], [0.8460, -0.3395, -0.1359], 4),
}


class PastP1(NamedTuple):
    """The paper scenario started at a pose of PAST_P1_POSES: the scenario, the mark P1
    hides on the straight path, and the TRUE start Y = [p_DC / d*; theta*u(R_DC)] (6,)."""

    scenario: object
    mark: int
    Y_true: np.ndarray


@pytest.fixture(scope="session", params=sorted(PAST_P1_POSES))
def past_p1(request, paper) -> PastP1:
    """Each pose of PAST_P1_POSES in turn (frozen data: safe to share)."""
    translation_m, thetau_rad, mark = PAST_P1_POSES[request.param]
    scenario = with_overrides(paper, **{"poses.X_TC_initial.translation_m": translation_m,
                                        "poses.X_TC_initial.thetau_rad": thetau_rad})
    X_DC = invert_pose(scenario.X_TD()) @ scenario.X_TC_initial()
    Y_true = np.concatenate([X_DC[:3, 3] / scenario.d_star_m(),
                             thetau_from_rotation(X_DC[:3, :3])])
    return PastP1(scenario, mark, Y_true)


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
