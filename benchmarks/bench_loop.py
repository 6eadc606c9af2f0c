"""Cost of the Drake servo loop on the built-in `paper` scenario.

Prints, from one run each, the figures it has targets for (2-core machine):

- rendered loop: the loop's wall time per frame against the rendering alone of the same
  camera poses (the same diagram's RgbdSensor at every joint position of the run, the mean
  per frame: the colour image, which is all a default run renders, and colour + label for
  a run with truth.label_image), target <= 1.15; its
  real-time factor at 25 Hz, 640x480, target >= 1.5, with and without the label image;
- ideal mode through the Drake diagram: the loop's real-time factor, target >= 100;
- the no-Drake ideal loop's real-time factor, target >= 300
  (benchmarks/bench_ideal_loop.py breaks it down);
- peak memory (maximum resident set) of a rendered paper run in a fresh process, as
  `/usr/bin/time -v` reports it, target <= 350 MB (--memory);
- the rendered Fig. 7 on the dynamic arm beside the kinematic one: status, largest
  tracking error, real-time factor (--dynamic);
- and the parts of a rendered frame: feature extraction, the controller alone; and, from
  one more default run with its extractor timed, the frame split in the loop itself (the
  same frames, so the machine's drift between measurements cancels): the render (the
  extractor's image evaluation), the extraction, and everything else.

    python benchmarks/bench_loop.py [--frames N] [--memory] [--dynamic] [--renderer gl]

``--renderer gl`` measures the rendered runs with RenderEngineGl (an X display needed, e.g.
``Xvfb :99 & DISPLAY=:99``); the ideal loops do not render.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from timing import timed  # benchmarks/timing.py, beside this script

from ivs_drake.core.features import extract_blobs, match_marks
from ivs_drake.drake import feature_extractor
from ivs_drake.drake.camera import check_renderer
from ivs_drake.drake.diagram import make_servo_diagram
from ivs_drake.drake.run import run_drake
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.scenario.choices import RENDERERS
from ivs_drake.servo.ideal_loop import run_ideal
from ivs_drake.servo.task import servo_law
from ivs_drake.servo.true_camera import TrueCamera

MEMORY_RUN = ("from ivs_drake.scenario import load_scenario; "
              "from ivs_drake.drake.run import run_drake; "
              "print(run_drake(load_scenario('paper'), mode='rendered').status)")


def _median_ms(fn, repeat: int) -> float:
    times = []
    for k in range(repeat):  # k spreads over the run's poses (replay) or repeats
        start = time.perf_counter()
        fn(k)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def _mean_ms(fn, count: int) -> float:
    """Mean wall time (ms) of fn(k) for k = 0 .. count - 1."""
    start = time.perf_counter()
    for k in range(count):
        fn(k)
    return 1e3 * (time.perf_counter() - start) / count


def _rate(run) -> tuple[int, float, float]:
    """(frames, simulated s, loop real-time factor) of a run."""
    frames, sim_s = len(run.log["t_s"]), float(run.log["t_s"][-1])
    return frames, sim_s, sim_s / run.loop_time_s


def in_loop_split(scenario) -> tuple[object, float, float]:
    """A default rendered run with the FeatureExtractor's frame timed: (run, render ms,
    extraction ms per frame). The render is the extractor's output computation less its
    extract_blobs call (the tracker's update, about 0.1 ms, counts as render)."""
    seconds = {"calc": 0.0, "extract": 0.0}
    calc, extract = feature_extractor.FeatureExtractor._calc_measurement, feature_extractor.extract_blobs

    feature_extractor.FeatureExtractor._calc_measurement = timed(seconds, "calc", calc)
    feature_extractor.extract_blobs = timed(seconds, "extract", extract)
    try:
        run = run_drake(scenario, mode="rendered")
    finally:
        feature_extractor.FeatureExtractor._calc_measurement = calc
        feature_extractor.extract_blobs = extract
    frames = len(run.log["t_s"])
    return (run, 1e3 * (seconds["calc"] - seconds["extract"]) / frames,
            1e3 * seconds["extract"] / frames)


def peak_memory_mb() -> float:
    """Maximum resident set (MB) of a rendered paper run in a child process (measured
    before this process grows: a forked child's peak counts the pages it inherits)."""
    subprocess.run([sys.executable, "-c", MEMORY_RUN], check=True, capture_output=True)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0  # kB on Linux


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100,
                        help="repeats per measurement of extraction and of the controller")
    parser.add_argument("--memory", action="store_true",
                        help="also measure the peak memory of a rendered run (a child process)")
    parser.add_argument("--dynamic", action="store_true",
                        help="also run the rendered Fig. 7 on the dynamic arm")
    parser.add_argument("--renderer", choices=RENDERERS, default="vtk",
                        help="the rendered runs' render engine (truth.renderer; gl needs an "
                             "X display, e.g. Xvfb); default vtk")
    args = parser.parse_args()
    if args.frames < 1:
        parser.error("--frames must be >= 1")
    try:
        check_renderer(args.renderer)
    except ValueError as error:
        parser.error(str(error))
    if args.memory:  # first: a forked child starts with this process's resident pages
        print(f"peak memory of a rendered paper run: {peak_memory_mb():.0f} MB  "
              "(target <= 350 MB)")
    scenario = with_overrides(load_scenario("paper"), **{"truth.renderer": args.renderer})
    print(f"render engine: {args.renderer}")

    rendered = run_drake(scenario, mode="rendered")  # the closed loop, Fig. 7 settings
    labelled = run_drake(with_overrides(scenario, **{"truth.label_image": True}),
                         mode="rendered")  # the same, with the label image every frame
    ideal = run_drake(scenario, mode="ideal")
    no_drake = run_ideal(scenario)

    # The rendering alone, at the rendered run's own joint positions, in the same diagram.
    truth = TrueCamera(scenario)
    desired, initial = truth.view(scenario.X_TD()), truth.view(scenario.X_TC_initial())
    system = make_servo_diagram(scenario, mode="rendered", initial_uv=initial.uv,
                                law=servo_law(scenario, "planned", desired.uv, desired.depth))
    simulator = Simulator(system.diagram)
    context = simulator.get_mutable_context()
    poses = rendered.log["q"]
    system.set_initial_positions(context, poses[0])
    sensor_context = system.sensor.GetMyContextFromRoot(context)
    color, label = system.sensor.color_image_output_port(), system.sensor.label_image_output_port()

    def replay(k):  # the camera at the run's k-th pose
        system.set_initial_positions(context, poses[k])
        context.SetTime(1e-3 * (k + 1))

    color.Eval(sensor_context)  # warm up the renderer
    # Every pose of the run, and the mean, as the loop's per-frame figure is (the marks'
    # image size, so the cost of a frame, changes along the path).
    render_ms = _mean_ms(lambda k: (replay(k), color.Eval(sensor_context)), len(poses))
    both_ms = _mean_ms(lambda k: (replay(k), color.Eval(sensor_context),
                                  label.Eval(sensor_context)), len(poses))
    rgba = color.Eval(sensor_context).data
    v = scenario.vision
    extract_ms = _median_ms(lambda k: match_marks(
        extract_blobs(rgba, threshold=v.threshold_gray, min_area_px=v.min_area_px,
                      max_area_px=v.max_area_px).uv, initial.uv, gate_px=v.gate_px),
        args.frames)
    controller = system.controller
    controller_context = controller.CreateDefaultContext()  # the system alone, fixed inputs
    inputs = {"features": initial.uv.ravel(), "found": np.ones(len(initial.uv)),
              "s_star": initial.uv.ravel(), "s_star_dot": np.zeros(initial.uv.size),
              "rho_star": rendered.task.plan.rho[0], "depth": initial.depth, "q": poses[0]}
    for name, value in inputs.items():
        controller.GetInputPort(name).FixValue(controller_context, value)
    features_port = controller.GetInputPort("features")
    qdot = controller.GetOutputPort("qdot")
    control_ms = _median_ms(lambda k: (
        features_port.FixValue(controller_context, initial.uv.ravel() + 1e-3 * (k + 1)),
        qdot.Eval(controller_context)), args.frames)

    print(f"rendering the run's {len(poses)} poses, colour 640x480: {render_ms:6.1f} ms/frame (mean)")
    print(f"rendering the run's poses, colour + label:      {both_ms:6.1f} ms/frame (mean)")
    print(f"feature extraction (OpenCV + match): {extract_ms:6.2f} ms/frame")
    print(f"controller (law + joint velocities): {control_ms:6.2f} ms/frame")
    split_run, render_in_loop_ms, extract_in_loop_ms = in_loop_split(scenario)
    split_ms = 1e3 * split_run.loop_time_s / len(split_run.log["t_s"])
    print(f"in the loop (one more default run, extractor timed): {split_ms:.1f} ms/frame = "
          f"render {render_in_loop_ms:.1f} + extraction {extract_in_loop_ms:.2f} + the rest "
          f"{split_ms - render_in_loop_ms - extract_in_loop_ms:.2f}; loop / its own render = "
          f"{split_ms / render_in_loop_ms:.2f}")
    for name, run, images, render in (("default", rendered, "colour", render_ms),
                                      ("label image", labelled, "colour + label", both_ms)):
        frames, sim_s, rtf = _rate(run)
        loop_ms = 1e3 * run.loop_time_s / frames
        print(f"rendered loop, Fig. 7, {name} ({run.status}, {frames} frames, {sim_s:.1f} s "
              f"simulated): {loop_ms:.1f} ms/frame; set-up (IK, teaching, first image, plan, "
              f"joint path) {run.wall_time_s - run.loop_time_s:.2f} s")
        print(f"  loop / ({images} rendering) = {loop_ms / render:.2f}  (target <= 1.15)")
        print(f"  real-time factor {rtf:.2f} without set-up, "
              f"{sim_s / run.wall_time_s:.2f} with it  (target >= 1.5)")
    frames, sim_s, rtf = _rate(ideal)
    print(f"ideal mode, Drake diagram ({ideal.status}, {frames} frames): loop "
          f"{1e3 * ideal.loop_time_s:.0f} ms, real-time factor {rtf:.0f}  (target >= 100); "
          f"with set-up {sim_s / ideal.wall_time_s:.1f}")
    frames, sim_s, rtf = _rate(no_drake)
    print(f"ideal loop, no Drake ({no_drake.status}, {frames} frames): loop "
          f"{1e3 * no_drake.loop_time_s:.0f} ms, real-time factor {rtf:.0f}  (target >= 300)")
    if args.dynamic:
        arm = with_overrides(scenario, **{"robot.arm_model": "dynamic"})
        for name, run in (("kinematic", rendered), ("dynamic", run_drake(arm, mode="rendered"))):
            frames, sim_s, rtf = _rate(run)
            print(f"rendered Fig. 7, {name} arm: {run.status}, {frames} frames, largest "
                  f"tracking error {run.max_tracking_error_px:.2f} px, final error "
                  f"{run.final_error_px:.3f} px, real-time factor {rtf:.2f} without set-up")


if __name__ == "__main__":
    main()
