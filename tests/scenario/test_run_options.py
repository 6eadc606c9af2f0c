"""The run options (mode, controller, potentials, planner, renderer, label image) are
overrides of the scenario's fields, validated once, before anything runs."""

import pytest
import yaml

from ivs_drake.scenario import load_scenario, scenario_from_dict
from ivs_drake.scenario.choices import MODES
from ivs_drake.scenario.run_config import RUN_OPTIONS, apply_run_options


def test_each_option_lands_in_its_field(paper):
    given = {"mode": "ideal", "controller": "ibvs-mean", "potentials": "none",
             "planner": "global", "renderer": "gl", "label_image": True}
    s = apply_run_options(paper, **given)
    for option, (section, field) in RUN_OPTIONS.items():
        assert getattr(getattr(s, section), field) == given[option], option
    assert s.name == paper.name  # an override is no new scenario: its record keeps the name
    before, after = paper.to_dict(), s.to_dict()
    for section, fields in before.items():  # every other field as it was
        if isinstance(fields, dict):
            overridden = {f for sec, f in RUN_OPTIONS.values() if sec == section}
            assert {k: v for k, v in after[section].items() if k not in overridden} == \
                {k: v for k, v in fields.items() if k not in overridden}, section
        else:
            assert after[section] == fields, section


def test_no_option_or_the_scenarios_own_values_keep_the_same_scenario(paper):
    assert apply_run_options(paper) is paper
    assert apply_run_options(paper, mode=paper.run.mode, controller=paper.control.law) is paper


@pytest.mark.parametrize("option, value", [("mode", "dreamt"), ("controller", "magic"),
                                           ("potentials", "some"), ("planner", "fast"),
                                           ("renderer", "ray"), ("label_image", "yes")])
def test_an_unknown_value_is_refused_naming_the_option(paper, option, value):
    with pytest.raises(ValueError, match=f"^--{option} must be "):
        apply_run_options(paper, prefix="--", **{option: value})


def test_the_mode_is_a_scenario_field_with_the_old_default(tmp_path):
    data = load_scenario("paper").to_dict()
    assert data.pop("run") == {"mode": "rendered"}  # a file without the section: rendered
    assert scenario_from_dict(data).run.mode == "rendered"
    data["run"] = {"mode": "ideal"}
    path = tmp_path / "ideal.yaml"
    path.write_text(yaml.safe_dump(data))
    assert load_scenario(str(path)).run.mode == "ideal"
    data["run"] = {"mode": "drake-ideal"}
    with pytest.raises(ValueError, match="run.mode: must be one of " +
                       ", ".join(repr(m) for m in MODES)):
        scenario_from_dict(data, "bad.yaml")
