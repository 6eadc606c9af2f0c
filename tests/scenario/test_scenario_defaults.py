"""Defaults of the scenario's sections, all missing keys in one error, and the built-in
scenarios unchanged (their to_dict() as recorded from the code before the defaults)."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from ivs_drake.scenario import (
    ControlConfig,
    PlannerConfig,
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
)
from ivs_drake.scenario.reconstruction_config import ReconstructionConfig
from ivs_drake.scenario.robot_config import RobotConfig
from ivs_drake.scenario.typed_yaml import to_data
from ivs_drake.scenario.types import PinholeCameraConfig
from ivs_drake.scenario.workcell_config import WorkcellConfig

HERE = Path(__file__).parent
PAPER_YAML = HERE.parents[1] / "ivs_drake" / "scenario" / "builtin" / "paper.yaml"
MINIMAL = {
    "name": "minimal",
    "target": {"preset": "planar_grid", "rows": 2, "columns": 2, "spacing_m": 0.08},
    "poses": {"X_TD": {"translation_m": [0.0, 0.0, -0.5], "thetau_rad": [0.0, 0.0, 0.0]},
              "X_TC_initial": {"translation_m": [0.02, 0.0, -0.6], "thetau_rad": [0, 0, 0.3]}},
    "d_star_estimate_m": 0.5,
}


def test_camera_defaults_are_the_papers_camera():
    camera = PinholeCameraConfig()
    np.testing.assert_array_equal(camera.intrinsics().K,
                                  [[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
    assert (camera.width_px, camera.height_px, camera.period_s, camera.skew_px) == \
        (640, 480, 0.04, 0.0)


def test_planner_and_control_defaults_are_paper_yamls_values():
    raw = yaml.safe_load(PAPER_YAML.read_text().replace("1.0e+4", "10000.0")
                         .replace("1.0e+3", "1000.0"))
    planner, control = PlannerConfig(), ControlConfig()
    for key, value in raw["planner"].items():
        if key == "guarded_pairs":
            continue
        got = getattr(planner, key)
        got = {k: getattr(got, k) for k in value} if isinstance(value, dict) else got
        assert got == value, key
    assert planner.guarded_pairs == "auto" and planner.potentials == "both"
    assert planner.method == "auto"
    for key, value in raw["control"].items():
        assert getattr(control, key) == value, key
    assert (control.lambda_per_s, control.converged_error_px, control.converged_hold_s,
            control.timeout_s) == (10.0, 0.5, 1.0, 60.0)


def test_a_scenario_needs_only_name_target_poses_and_d_star():
    scenario = scenario_from_dict(MINIMAL)
    assert scenario.camera == PinholeCameraConfig() and scenario.planner == PlannerConfig()
    assert scenario.control == ControlConfig() and scenario.robot == RobotConfig()
    assert scenario_from_dict(yaml.safe_load(scenario.to_yaml())) == scenario


def test_d_star_estimate_is_required():
    data = {k: v for k, v in MINIMAL.items() if k != "d_star_estimate_m"}
    with pytest.raises(ValueError, match=r"^x\.yaml: d_star_estimate_m: missing required key$"):
        scenario_from_dict(data, "x.yaml")


def test_every_missing_key_of_a_section_in_one_error():
    with pytest.raises(ValueError, match=r"^x\.yaml: missing required keys: name, target, "
                                         r"poses, d_star_estimate_m$"):
        scenario_from_dict({}, "x.yaml")
    data = dict(MINIMAL, target={"parts": []})
    with pytest.raises(ValueError, match=r"^x\.yaml: target: missing required keys: "
                                         r"target\.reference_part, target\.mark_radius_m$"):
        scenario_from_dict(data, "x.yaml")
    data = dict(MINIMAL, poses={"X_TD": {}})
    with pytest.raises(ValueError, match=r"^x\.yaml: poses\.X_TC_initial: missing required key$"):
        scenario_from_dict(data, "x.yaml")
    data = dict(MINIMAL, poses={"X_TD": {}, "X_TC_initial": MINIMAL["poses"]["X_TD"]})
    with pytest.raises(ValueError, match=r"poses\.X_TD: missing required keys: "
                                         r"poses\.X_TD\.translation_m, poses\.X_TD\.thetau_rad$"):
        scenario_from_dict(data, "x.yaml")


def _contains(recorded, now, path=""):
    """Every key of ``recorded`` is in ``now`` with the same value."""
    if isinstance(recorded, dict):
        assert isinstance(now, dict), path
        for key, value in recorded.items():
            assert key in now, f"{path}.{key}"
            _contains(value, now[key], f"{path}.{key}")
    else:
        assert now == recorded, path


@pytest.mark.parametrize("name", builtin_scenarios())
def test_builtin_scenarios_load_as_before(name):
    """A built-in file keeps its meaning: to_dict() equals the recorded one
    (tests/scenario/builtin_to_dict.json) exactly, but for defaulted fields that the file
    does not write: the robot section's and the global stage's new fields (aim_steps, on)
    and the reconstruction, workcell and run sections, which must hold their defaults (an
    empty workcell, rendered mode)."""
    recorded = json.loads((HERE / "builtin_to_dict.json").read_text())[name]
    now = load_scenario(name).to_dict()
    _contains(recorded.pop("robot"), now.pop("robot"), "robot")
    assert now["planner"]["global_stage"].pop("aim_steps") is True
    assert now.pop("planner") == recorded.pop("planner")
    assert now.pop("reconstruction") == to_data(ReconstructionConfig())
    assert now.pop("workcell") == to_data(WorkcellConfig())
    assert now.pop("run") == {"mode": "rendered"}
    assert WorkcellConfig().empty
    assert now == recorded


# ---------------------------------------------------------------- the scenario's own checks
@pytest.fixture(scope="module")
def paper_data():
    return load_scenario("paper").to_dict()


def test_a_repeated_guarded_pair_is_refused(paper_data):
    data = copy.deepcopy(paper_data)
    data["planner"]["guarded_pairs"].append([6, "P1"])
    with pytest.raises(ValueError, match=r"^x\.yaml: planner\.guarded_pairs\[7\]: repeats the "
                                         r"pair \(mark 6, part 'P1'\) of guarded_pairs\[1\]$"):
        scenario_from_dict(data, "x.yaml")


@pytest.mark.parametrize("field", ["alpha_px", "constraints.border_margin_px"])
def test_a_border_margin_the_image_cannot_hold_is_refused(paper_data, field):
    data = copy.deepcopy(paper_data)
    section, _, name = ("planner." + field).rpartition(".")
    node = data
    for key in section.split("."):
        node = node[key]
    node[name] = 239.9  # just inside half of the 480 px side
    data["planner"]["alpha_px"] = max(data["planner"]["alpha_px"], 239.95)  # above the margin
    scenario_from_dict(data, "x.yaml")
    for value in (240.0, 1e300):
        node[name] = value
        if field != "alpha_px":  # alpha_px must stay beyond it: the first refused of the two
            data["planner"]["alpha_px"] = 2 * value + 1.0
        with pytest.raises(ValueError, match=r"^x\.yaml: planner\.(alpha_px|constraints\."
                                             r"border_margin_px): must be < half the "
                                             r"image \(240 px: the 640 x 480 px image"):
            scenario_from_dict(data, "x.yaml")
