"""The workcell section: loading, refusals, and the true camera's view through it."""

import numpy as np
import pytest

from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.true_camera import TrueCamera


def _sphere(name, p_W, radius_m=0.02):
    return {"name": name, "shape": "sphere", "radius_m": radius_m,
            "X_WO": {"translation_m": list(p_W), "thetau_rad": [0, 0, 0]}}


def _line_of_sight_point(scenario, mark: int, camera: str, fraction: float) -> np.ndarray:
    """A point (3,) in W on the segment from the camera (initial or desired) to a mark."""
    X_WT = scenario.X_WT()
    X_TC = scenario.X_TC_initial() if camera == "initial" else scenario.X_TD()
    p_WC = (X_WT @ X_TC)[:3, 3]
    p_WM = X_WT[:3, :3] @ scenario.p_TM()[mark] + X_WT[:3, 3]
    return p_WC + fraction * (p_WM - p_WC)


def test_an_obstacle_on_a_line_of_sight_hides_that_mark_and_is_named():
    """Ground truth: a sphere on the initial camera's line of sight to mark index 3 hides
    exactly that mark, named 'obstacle ball'; moved 5 cm off the line it hides none."""
    paper = load_scenario("paper")
    on_line = _line_of_sight_point(paper, 3, "initial", 0.5)
    s = with_overrides(paper, **{"workcell.obstacles": [_sphere("ball", on_line)]})
    view = TrueCamera(s).view(s.X_TC_initial())
    assert np.flatnonzero(view.hidden).tolist() == [3]
    assert s.occluder_names()[view.hidden_by[3]] == "obstacle ball"
    off_line = on_line + np.array([0.0, 0.0, 0.05])
    s = with_overrides(paper, **{"workcell.obstacles": [_sphere("ball", off_line)]})
    assert not TrueCamera(s).view(s.X_TC_initial()).hidden.any()


def test_workcell_loads_every_shape_and_keeps_the_order_of_names():
    paper = load_scenario("paper")
    cell = {"table": {"top_z_m": 0.0},
            "obstacles": [_sphere("ball", [0.4, 0.4, 0.3]),
                          {"name": "post", "shape": "cylinder", "radius_m": 0.02,
                           "length_m": 0.3, "X_WO": {"translation_m": [0.4, -0.4, 0.15],
                                                     "thetau_rad": [0, 0, 0]}},
                          {"name": "crate", "shape": "box", "size_m": [0.1, 0.2, 0.1],
                           "X_WO": {"translation_m": [-0.4, 0.4, 0.05],
                                    "thetau_rad": [0, 0, 0.3]}}]}
    s = with_overrides(paper, workcell=cell)
    assert s.workcell.names() == ["ball", "post", "crate", "table"]
    assert [p.shape for p in s.workcell.primitives()] == ["sphere", "cylinder", "box", "box"]
    assert s.occluder_names()[-4:] == ["obstacle ball", "obstacle post", "obstacle crate",
                                       "the table"]


@pytest.mark.parametrize("cell, message", [
    ({"obstacles": [{"name": "b", "shape": "box", "radius_m": 0.1,
                     "X_WO": {"translation_m": [1, 1, 1], "thetau_rad": [0, 0, 0]}}]},
     "workcell.obstacles[0].size_m: missing required key"),
    ({"obstacles": [{"name": "b", "shape": "sphere", "radius_m": 0.1, "length_m": 0.2,
                     "X_WO": {"translation_m": [1, 1, 1], "thetau_rad": [0, 0, 0]}}]},
     "workcell.obstacles[0].length_m: is not a field of a sphere"),
    ({"obstacles": [_sphere("b", [1, 1, 1], -0.1)]}, "radius_m: must be in (0, 20] m"),
    ({"obstacles": [_sphere("b", [1, 1, 1]), _sphere("b", [1, 2, 1])]},
     "obstacles[1].name: 'b' is the name of obstacles[0]"),
    ({"obstacles": [_sphere("table", [1, 1, 1])]}, "is the name of the table"),
    ({"table": {"top_z_m": 0.1}}, "workcell.table.top_z_m: the table's top (0.1 m) is above"),
    ({"planning_clearance_m": -0.01}, "planning_clearance_m: must be in [0, 0.5] m"),
    ({"obstacles": [{**_sphere("b", [1, 1, 1]), "rgba": [1, 1, 1, 1]}]},
     "as bright as a mark"),
])
def test_bad_workcells_are_refused_with_the_field(cell, message):
    with pytest.raises(ValueError) as error:
        with_overrides(load_scenario("paper"), workcell=cell)
    assert message in str(error.value)


def test_an_obstacle_through_the_target_is_refused():
    """A sphere around a point between two marks of one plate (no mark inside it, part of
    the plate inside): refused, because it cuts the plate."""
    paper = load_scenario("paper")
    X_WT = paper.X_WT()
    p_TM = paper.p_TM()
    between = X_WT[:3, :3] @ (0.5 * (p_TM[0] + p_TM[1])) + X_WT[:3, 3]
    with pytest.raises(ValueError, match="'ball' intersects the target"):
        with_overrides(paper, **{"workcell.obstacles": [_sphere("ball", between, 0.01)]})
