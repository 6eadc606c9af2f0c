"""The supervisor's honest outcomes: a camera pose that is not finite, and run figures
that are not finite (JSON has neither NaN nor inf)."""

import json
import math

import numpy as np

from ivs_drake.scenario import load_scenario
from ivs_drake.servo.supervisor import Supervisor, honest_metrics, null_non_finite


def _metrics(status="converged", **run):
    return {"run": {"status": status, "message": "t = 2.00 s: error 0.1 px RMS",
                    "final_error_px": 0.1, **run},
            "plan": {"status": "converged", "margins": [1.0, 2.0, 3.0]}}


def test_a_converged_run_with_an_infinite_figure_has_diverged():
    metrics = _metrics(max_camera_acceleration_m_s2=math.inf,
                       max_velocity_jump_deg_s=np.float64("nan"))
    metrics["plan"]["margins"][1] = -math.inf
    honest_metrics(metrics)
    assert metrics["run"]["non_finite"] == ["run.max_camera_acceleration_m_s2",
                                            "run.max_velocity_jump_deg_s", "plan.margins[1]"]
    assert metrics["run"]["status"] == "diverged"
    assert metrics["run"]["message"] == (
        "figures not finite (NaN or infinite): run.max_camera_acceleration_m_s2, "
        "run.max_velocity_jump_deg_s, plan.margins[1]")
    assert metrics["run"]["max_camera_acceleration_m_s2"] is None
    assert metrics["plan"]["margins"] == [1.0, None, 3.0]
    json.dumps(metrics, allow_nan=False)  # what write_metrics refuses otherwise


def test_a_failed_run_keeps_its_status_and_a_finite_one_is_unchanged():
    failed = honest_metrics(_metrics("fov_exit", max_velocity_jump_m_s=math.inf))
    assert failed["run"]["status"] == "fov_exit" and failed["run"]["non_finite"] == [
        "run.max_velocity_jump_m_s"]
    assert failed["run"]["message"] == "t = 2.00 s: error 0.1 px RMS"
    finite = _metrics(frames=3, hidden={"7": 2}, flag=True, none=None)
    assert honest_metrics(json.loads(json.dumps(finite))) == finite
    assert null_non_finite([1.0, [math.nan], {"a": math.inf}]) == ["[1][0]", "[2].a"]


def test_a_camera_pose_that_is_not_finite_has_diverged():
    paper = load_scenario("paper")
    s_star = paper.desired_image()
    watch = Supervisor.for_task(paper.control, paper.camera, paper.part_names(), s_star,
                                path_duration_s=1.0, distance0_m=0.6)
    n = len(s_star)
    found, clear = np.ones(n, bool), np.zeros(n, bool)
    assert watch.check(0.04, s_star + 5.0, found, clear, clear, 0.6) == (None, "")
    status, message = watch.check(0.08, s_star + 5.0, found, clear, clear, math.nan)
    assert status == "diverged"
    assert message == "t = 0.08 s (frame 2): the camera's pose is not finite"
