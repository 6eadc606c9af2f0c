"""docs/extending.md's law, as the page gives it: loaded as a plugin, run by the ideal loop,
its first twist the damped least-squares formula recomputed here."""

import re
from pathlib import Path

import numpy as np

from ivs_drake.core import laws
from ivs_drake.core.interaction import interaction_matrix_pixels
from ivs_drake.scenario import load_scenario
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.supervisor import RUN_STATUSES

DOC = Path(__file__).resolve().parents[2] / "docs" / "extending.md"


def test_the_pages_law_runs(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.DOTALL)
    plugin = tmp_path / "damped_ibvs.py"
    plugin.write_text(blocks[0])
    assert laws.load_plugin(plugin) == ("damped-ibvs",)
    try:
        scenario = load_scenario("paper")
        run = run_ideal(scenario, "damped-ibvs")
    finally:
        laws.unregister_law("damped-ibvs")
    assert run.status in RUN_STATUSES and run.controller == "damped-ibvs"
    assert len(run.log["t_s"]) > 5 and run.task is None  # no plan: it tracks none
    s, Z, goal = run.log["s"][0], run.log["depth_m"][0], run.s_goal
    L = interaction_matrix_pixels(s, Z, scenario.camera.intrinsics().K)
    mu = 0.01 * np.sum(np.linalg.svd(L, compute_uv=False) ** 2) / 6.0  # trace(L^T L) / 6
    A = np.vstack([L, np.sqrt(mu) * np.eye(6)])  # the damped problem as least squares
    b = np.concatenate([(s - goal).ravel(), np.zeros(6)])
    expected = -scenario.control.lambda_per_s * np.linalg.lstsq(A, b, rcond=None)[0]
    np.testing.assert_allclose(run.log["T_c"][0], expected, rtol=1e-9, atol=1e-12)
