"""A task as data: the target, the camera, the poses and every parameter of a run, with units.

Scenarios are typed YAML files (``ivs_drake/scenario/builtin/*.yaml``, or your own), loaded into
frozen dataclasses whose fields are checked with a message naming the file and the field:

- :mod:`.scenario`: :class:`Scenario`, its marks, poses and images; :mod:`.consistency`:
  its checks across sections;
- :mod:`.loader`: :func:`load_scenario`, :func:`with_overrides`, :func:`scenario_from_dict`,
  :func:`builtin_scenarios`;
- :mod:`.control_config`: the IBVS control (``control``);
- :mod:`.robot_config`: the arm (``robot``); :mod:`.sensor_config`: the feature extraction
  (``vision``) and the true camera (``truth``); :mod:`.reconstruction_config`: what decides
  a planar target's reconstruction (``reconstruction``); :mod:`.workcell_config`: the table
  and obstacles around the arm and the target (``workcell``);
- :mod:`.types`: the target (marks, parts), the camera and the poses (explicit or look-at);
- :mod:`.presets`: targets written in a few lines (planar_grid, box, paper; docs/targets.md);
- :mod:`.planner_config`: the planner (``planner``), its path constraints and global stage;
- :mod:`.choices`: the run options (potentials, controllers, modes, planners, arm models),
  each declared once, and :func:`~.choices.check_option`;
- :mod:`.typed_yaml`: the YAML reader and the typed builder (safe, bounded).
"""

from .control_config import ControlConfig
from .loader import (
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
    shadows_builtin,
    with_overrides,
)
from .planner_config import PlannerConfig
from .reconstruction_config import ReconstructionConfig
from .robot_config import RobotConfig
from .scenario import Scenario
from .sensor_config import TruthConfig, VisionConfig
from .workcell_config import WorkcellConfig

__all__ = ["ControlConfig", "PlannerConfig", "ReconstructionConfig", "RobotConfig", "Scenario",
           "TruthConfig", "VisionConfig", "WorkcellConfig", "builtin_scenarios", "load_scenario",
           "scenario_from_dict", "shadows_builtin", "with_overrides"]
