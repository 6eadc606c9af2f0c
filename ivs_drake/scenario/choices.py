"""The options of a run, shared by the Python API, the scenario files and the command line.

Each option is declared once, as a ``Literal`` type (the annotation of the scenario's field,
which the YAML loader checks) whose values are the tuple beside it (the command line's
choices); :func:`check_option` refuses any other value with the same message everywhere.
The control laws are the exception: they are registered (:mod:`ivs_drake.core.laws`), so
that a law is one file and one registration line.
"""

from __future__ import annotations

import reprlib
from typing import Literal, get_args

from ..core.laws import builtin_law_names

#: The planner's repulsive potentials: both (the paper's Fig. 7), the visibility potential
#: only (Fig. 6), none: attraction only (Fig. 5).
Potentials = Literal["both", "visibility", "none"]
POTENTIALS = get_args(Potentials)

#: The built-in control laws (:mod:`ivs_drake.core.builtin_laws`): the paper's tracking of
#: the planned trajectories, and classic IBVS to s* with the interaction matrix at the
#: current features, at the desired ones, or their mean (the baselines), and
#: position-based servoing on the pose reconstructed from s* and s at every frame (sec.
#: 3.1; baseline, :func:`ivs_drake.core.control.pbvs_law`): "planned", "ibvs-current",
#: "ibvs-desired", "ibvs-mean", "pbvs". A run may also name a law registered later (a
#: plugin: :func:`ivs_drake.core.laws.law_names`); a campaign runs built-in laws.
CONTROLLERS = builtin_law_names()

#: How the camera is simulated in the Drake diagram: rendered images and OpenCV feature
#: extraction, or the ideal camera (exact projections, ray-cast occlusion).
Mode = Literal["rendered", "ideal"]
MODES = get_args(Mode)
#: How a run was made, as its record says it (metrics.json's and run_data.npz's ``mode``):
#: a Drake run's mode (scenario.run.mode), or "ideal-loop", the loop without Drake
#: (ivs_drake.servo.ideal_loop.run_ideal).
RECORD_MODES = (*MODES, "ideal-loop")

#: The planner's stages: "auto", the paper's potential field then, when it fails, the
#: global stage; "potential-field", the paper's method alone; "global", the global stage
#: alone (ivs_drake.servo.planning).
Planner = Literal["auto", "potential-field", "global"]
PLANNERS = get_args(Planner)

#: The global stage's search (ivs_drake.core.global_planner): RRT-Connect.
GlobalMethod = Literal["rrt-connect"]
GLOBAL_METHODS = get_args(GlobalMethod)

#: The arm in the Drake diagram: "kinematic", the paper's ideal velocity-controlled robot
#: (joint velocities integrated exactly), or "dynamic", a simulated plant whose joint
#: controller tracks the commanded velocities (ivs_drake.scenario.RobotConfig).
ArmModel = Literal["kinematic", "dynamic"]
ARM_MODELS = get_args(ArmModel)

#: The render engine of a rendered run's camera: "vtk", Drake's RenderEngineVtk (the
#: default: headless, needs nothing else), or "gl", RenderEngineGl (a frame in 0.3-0.6
#: times VTK's time on these machines: docs/benchmarks.md; needs an X display, e.g. Xvfb).
Renderer = Literal["vtk", "gl"]
RENDERERS = get_args(Renderer)


def check_option(name: str, value, allowed: tuple):
    """``value`` when it is one of ``allowed`` (e.g. :data:`POTENTIALS`; None may be one,
    for "the scenario's"), else ValueError "NAME must be one of 'a', 'b', got VALUE"."""
    if not (isinstance(value, str | None) and value in allowed):
        choices = ", ".join(repr(option) for option in allowed)
        raise ValueError(f"{name} must be one of {choices}, got {reprlib.repr(value)}")
    return value
