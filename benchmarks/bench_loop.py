"""Cost of the rendered closed loop on the built-in `paper` scenario (issue: Drake diagram).

Prints, from one run, the time per 640x480 frame of rendering (colour; colour + label),
of feature extraction (OpenCV threshold, regions, centroids, gated matching), of the
control law (tracking law + camera Jacobian + joint velocities), and of the whole closed
loop (Fig. 7 settings), with the ratios the issue sets targets for:
loop / rendering <= 1.25 and extraction <= 2 ms.

    python benchmarks/bench_loop.py [--frames N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from ivs_drake.core.features import extract_blobs, match_marks
from ivs_drake.drake.diagram import make_servo_diagram
from ivs_drake.drake.run import _Kinematics, run_drake
from ivs_drake.scenario import load_scenario
from ivs_drake.true_camera import TrueCamera


def _median_ms(fn, repeat: int) -> float:
    times = []
    for k in range(repeat):  # k spreads over the run's poses (replay) or repeats
        start = time.perf_counter()
        fn(k)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100,
                        help="frames per measurement of rendering, extraction, control")
    args = parser.parse_args()
    if args.frames < 1:
        parser.error("--frames must be >= 1")
    scenario = load_scenario("paper")
    truth = TrueCamera(scenario)
    desired, initial = truth.view(scenario.X_TD()), truth.view(scenario.X_TC_initial())
    system = make_servo_diagram(scenario, mode="rendered", controller="planned",
                                s_star=desired.uv, Z_star=desired.depth, initial_uv=initial.uv)
    kin = _Kinematics(scenario)
    q, ok, _ = kin.ik(scenario.robot.X_WT.X() @ scenario.X_TC_initial(), scenario.robot.q_seed_rad)
    assert ok
    simulator = Simulator(system.diagram)
    context = simulator.get_mutable_context()
    system.set_initial_positions(context, q)
    simulator.Initialize()
    sensor_context = system.sensor.GetMyContextFromRoot(context)
    color, label = system.sensor.color_image_output_port(), system.sensor.label_image_output_port()

    run = run_drake(scenario, mode="rendered")  # the closed loop, Fig. 7 settings
    poses = run.log["q"]

    def replay(k):  # the camera at the run's k-th pose: rendering alone, the same frames
        system.set_initial_positions(context, poses[k % len(poses)])
        context.SetTime(1e-3 * (k + 1))

    color.Eval(sensor_context)  # warm up the renderer
    frames_n = min(args.frames, len(poses))
    render_ms = _median_ms(lambda k: (replay(k), color.Eval(sensor_context)), frames_n)
    both_ms = _median_ms(lambda k: (replay(k), color.Eval(sensor_context),
                                    label.Eval(sensor_context)), frames_n)
    rgba = color.Eval(sensor_context).data
    v = scenario.vision
    extract_ms = _median_ms(lambda k: match_marks(
        extract_blobs(rgba, threshold=v.threshold_gray, min_area_px=v.min_area_px,
                      max_area_px=v.max_area_px).uv, initial.uv, gate_px=v.gate_px),
        args.frames)
    controller = system.controller
    controller_context = controller.CreateDefaultContext()  # the system alone, fixed inputs
    task = system.source.task(system.source.GetMyContextFromRoot(context))
    inputs = {"features": initial.uv.ravel(), "found": np.ones(len(initial.uv)),
              "s_star": initial.uv.ravel(), "s_star_dot": np.zeros(initial.uv.size),
              "rho_star": task.plan.rho[0], "depth": initial.depth, "q": q}
    for name, value in inputs.items():
        controller.GetInputPort(name).FixValue(controller_context, value)
    features_port = controller.GetInputPort("features")
    qdot = controller.GetOutputPort("qdot")
    control_ms = _median_ms(lambda k: (
        features_port.FixValue(controller_context, initial.uv.ravel() + 1e-3 * (k + 1)),
        qdot.Eval(controller_context)), args.frames)

    frames = len(run.log["t_s"])
    sim_s = float(run.log["t_s"][-1])
    loop_ms = 1e3 * run.loop_time_s / frames
    print(f"rendering, colour 640x480:           {render_ms:6.1f} ms/frame")
    print(f"rendering, colour + label:           {both_ms:6.1f} ms/frame")
    print(f"feature extraction (OpenCV + match): {extract_ms:6.2f} ms/frame  (target <= 2 ms)")
    print(f"control law + joint velocities:      {control_ms:6.2f} ms/frame")
    print(f"closed loop, Fig. 7 ({run.status}, {frames} frames, {sim_s:.1f} s simulated): "
          f"{loop_ms:.1f} ms/frame; set-up (IK, teaching, plan, joint path) "
          f"{run.wall_time_s - run.loop_time_s:.2f} s; real-time factor "
          f"{sim_s / run.wall_time_s:.2f} with set-up, {sim_s / run.loop_time_s:.2f} without")
    print(f"loop / colour rendering = {loop_ms / render_ms:.2f}  (target <= 1.25; the loop also "
          f"renders the label image for ground truth: loop / (colour + label) = "
          f"{loop_ms / both_ms:.2f})")


if __name__ == "__main__":
    main()
