"""docs/targets.md and docs/examples/: every example loads, and the doc shows each file."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from ivs_drake.scenario import load_scenario, scenario_from_dict
from ivs_drake.scenario.reconstruction_config import ReconstructionConfig
from ivs_drake.scenario.typed_yaml import from_data, read_yaml
from ivs_drake.scenario.types import Pose
from ivs_drake.servo.ideal_loop import run_ideal

ROOT = Path(__file__).parents[2]
DOC = (ROOT / "docs" / "targets.md").read_text()
BLOCKS = re.findall(r"```yaml\n(.*?)```", DOC, flags=re.DOTALL)
EXAMPLES = sorted((ROOT / "docs" / "examples").glob("*.yaml"))


def test_the_doc_has_its_sections():
    headings = re.findall(r"^## (.+)$", DOC, flags=re.MULTILINE)
    assert headings[:4] == ["Conventions", "What the method needs of a target", "Look-at poses",
                            "Target presets"]
    assert "Planar targets" in headings and "Defaults" in headings
    assert "reconstruction.n_star_prior" in DOC and "reconstruction_ambiguous" in DOC
    for preset in ("planar_grid", "box", "paper"):
        assert f"### `{preset}`" in DOC


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_every_yaml_block_of_the_doc_loads(k, tmp_path):
    data = yaml.safe_load(BLOCKS[k])
    if "name" in data:
        path = tmp_path / "block.yaml"
        path.write_text(BLOCKS[k])
        scenario = load_scenario(path)
        assert scenario_from_dict(yaml.safe_load(scenario.to_yaml())) == scenario
    elif "reconstruction" in data:  # a section on its own
        config = from_data(ReconstructionConfig, data["reconstruction"])
        assert np.allclose(config.n_star_prior_unit(), [0.0, 0.0, 1.0])
    else:  # a pose written as a look-at
        for value in data.values():
            assert from_data(Pose, value).X().shape == (4, 4)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_file_is_in_the_doc_and_loads(path):
    assert path.read_text() in BLOCKS
    assert load_scenario(path).name == path.stem


def test_a_planar_3x3_scenario_fits_in_15_lines():
    path = ROOT / "docs" / "examples" / "planar_grid.yaml"
    assert len(path.read_text().splitlines()) <= 15
    scenario = load_scenario(path)
    assert len(scenario.target.parts) == 1 and len(scenario.mark_ids()) == 9
    assert set(read_yaml(path)) == {"name", "target", "poses", "d_star_estimate_m"}


def test_the_paper_target_example_is_paper_yaml_but_the_arm_and_the_guarded_pairs():
    example = load_scenario(ROOT / "docs" / "examples" / "paper_target.yaml")
    paper = load_scenario("paper")
    assert example.target == paper.target and example.poses == paper.poses
    assert example.camera == paper.camera and example.control == paper.control
    assert example.planner.guarded_pairs == "auto" and example.robot.X_WBase is None  # placed
    # auto finds paper.yaml's pairs (marks 5-11 behind P1) and those behind P3's plane
    assert set(paper.planner.guarded_pairs) < set(example.guarded_pair_names())


def test_the_box_example_converges_in_the_ideal_loop():
    result = run_ideal(load_scenario(ROOT / "docs" / "examples" / "box.yaml"))
    assert result.status == "converged", result.message
