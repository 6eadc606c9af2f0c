"""The servo diagram as a Drake user sees it: built with the plan, named exported ports,
loggers at the video rate, one Simulator.AdvanceTo ended by the monitor, one law per frame."""

import gc
import weakref

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from ivs_drake.core.servo_law import ServoLaw
from ivs_drake.drake.diagram import make_servo_diagram
from ivs_drake.drake.prepare import prepare_run
from ivs_drake.drake.run import run_drake
from ivs_drake.drake.task_setup import exact_camera
from ivs_drake.scenario.run_config import apply_run_options
from ivs_drake.servo.task import servo_law

PORTS = {"q", "X_WC", "view", "depth", "features", "found", "s_star", "s_star_dot", "rho_star",
         "T_c", "qdot", "failure", "joint_limit", "min_clearance", "clearance"}


@pytest.fixture(scope="module")
def built(paper):
    prepared = prepare_run(apply_run_options(paper, mode="ideal", controller="planned"))
    kin, setup = prepared.kin, prepared.setup
    assert setup.task.plan.ok and all(check.ok for check in prepared.checks)
    system = make_servo_diagram(
        paper, mode="ideal", law=servo_law(paper, "planned", setup.s_star, setup.Z_star),
        initial_uv=exact_camera(paper).view(paper.X_TC_initial()).uv,
        trajectory=setup.task.trajectory)
    return kin, setup, system


def test_the_diagram_exports_named_ports(built):
    _, _, system = built
    d = system.diagram
    names = {d.get_output_port(i).get_name() for i in range(d.num_output_ports())}
    assert names == PORTS  # ideal mode, kinematic arm: no images, no torques


def test_one_advance_to_logs_every_frame(built, paper):
    kin, setup, system = built
    simulator = Simulator(system.diagram)
    context = simulator.get_mutable_context()
    system.set_initial_positions(context, setup.q_initial)
    simulator.AdvanceTo(1.0)
    T = paper.camera.period_s
    times, q_log = system.log("q", context)
    np.testing.assert_allclose(times, T * np.arange(round(1.0 / T) + 1), atol=1e-12)
    np.testing.assert_allclose(q_log[:, -1], system.port("q", context), atol=1e-12)
    X_WC = system.port("X_WC", context)
    assert isinstance(X_WC, RigidTransform)
    np.testing.assert_allclose(X_WC.GetAsMatrix4(), kin.camera_pose(system.port("q", context)),
                               atol=1e-12)
    _, s_star = system.log("s_star", context)  # the plan's reference, frame by frame
    np.testing.assert_allclose(s_star[:, 10], setup.task.trajectory.s_star(10 * T).ravel(),
                               atol=1e-9)
    _, views = system.log("view", context)
    assert len(views) == len(times) and all(v.found.all() for v in views)


def test_the_monitor_ends_the_run_and_the_law_runs_once_per_frame(paper, monkeypatch):
    """Rendered Fig. 5 (attraction only): a mark leaves the image after about 3 s. The
    FeatureExtractor commits each frame with an unrestricted update; the controller samples
    its command in the same update, so the law is evaluated once per frame (twice before)."""
    calls = []
    twist = ServoLaw.twist

    def counted(self, *args, **kwargs):
        calls.append(1)
        return twist(self, *args, **kwargs)

    monkeypatch.setattr(ServoLaw, "twist", counted)
    run = run_drake(paper, mode="rendered", potentials="none")
    assert run.status == "fov_exit", run.message
    frames = len(run.log["t_s"])
    # The supervisor's status stopped the simulator at the frame the mark was lost, long
    # before the frame budget (the path's end plus the timeout).
    assert f"(frame {frames - 1})" in run.message
    assert run.log["t_s"][-1] == pytest.approx((frames - 1) * paper.camera.period_s)
    assert run.log["t_s"][-1] < run.task.trajectory.duration_s
    assert len(calls) == frames - 1  # once per frame; none at the frame that lost the mark


def test_a_finished_run_frees_its_diagram(paper, monkeypatch):
    """run_drake releases the servo diagram when the run ends (ServoDiagram.release): the
    diagram, its plant and the law its controller held are freed once the run returns,
    so that a campaign's worker does not keep one diagram per trial."""
    import ivs_drake.drake.run as run_module

    built = {}
    make = run_module.make_servo_diagram

    def spied(*args, **kwargs):
        system = make(*args, **kwargs)
        built.update(diagram=weakref.ref(system.diagram), plant=weakref.ref(system.station.plant),
                     law=weakref.ref(kwargs["law"]))
        return system

    monkeypatch.setattr(run_module, "make_servo_diagram", spied)
    run = run_drake(paper, mode="ideal", potentials="none")
    assert run.status == "fov_exit" and len(run.log["t_s"]) > 10  # it ran, then stopped
    gc.collect()
    assert {name: ref() is None for name, ref in built.items()} == dict.fromkeys(built, True)
