"""A task as data: the target, the camera, the poses and every parameter of a run, with units.

Scenarios are typed YAML files (``ivs_drake/scenarios/*.yaml``, or your own), loaded into
frozen dataclasses whose fields are checked with a message naming the file and the field:

- :mod:`.scenario`: :class:`Scenario` and its planner and control sections,
  :func:`load_scenario`, :func:`with_overrides`, :func:`scenario_from_dict`;
- :mod:`.robot_config`: the arm (``robot``); :mod:`.sensor_config`: the feature extraction
  (``vision``) and the true camera (``truth``); :mod:`.reconstruction_config`: what decides
  a planar target's reconstruction (``reconstruction``); :mod:`.workcell_config`: the table
  and obstacles around the arm and the target (``workcell``);
- :mod:`.types`: the target (marks, parts), the camera and the poses (explicit or look-at);
- :mod:`.presets`: targets written in a few lines (planar_grid, box, paper; docs/targets.md);
- :mod:`.planner_config`: the planner's path constraints and global stage;
- :mod:`.choices`: the run options (potentials, controllers, modes, planners, arm models),
  each declared once, and :func:`~.choices.check_option`;
- :mod:`.typed_yaml`: the YAML reader and the typed builder (safe, bounded).
"""

from .reconstruction_config import ReconstructionConfig
from .robot_config import RobotConfig
from .scenario import (
    ControlConfig,
    PlannerConfig,
    Scenario,
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
    with_overrides,
)
from .sensor_config import TruthConfig, VisionConfig
from .workcell_config import WorkcellConfig

__all__ = ["ControlConfig", "PlannerConfig", "ReconstructionConfig", "RobotConfig", "Scenario",
           "TruthConfig", "VisionConfig", "WorkcellConfig", "builtin_scenarios", "load_scenario",
           "scenario_from_dict", "with_overrides"]
