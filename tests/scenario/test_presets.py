"""Target presets (ivs_drake.scenario.presets) against geometry computed by hand."""

import copy
import itertools

import numpy as np
import pytest

from ivs_drake.scenario import load_scenario, scenario_from_dict

X_TD = {"translation_m": [0.0, 0.0, -0.5], "thetau_rad": [0.0, 0.0, 0.0]}


def scenario(target, X_TD=X_TD, X_TC=None, d_star=0.5):
    X_TC = X_TC or {"translation_m": [0.01, 0.0, -0.55], "thetau_rad": [0.0, 0.0, 0.2]}
    return scenario_from_dict({"name": "t", "target": target, "d_star_estimate_m": d_star,
                               "poses": {"X_TD": X_TD, "X_TC_initial": X_TC}}, "t.yaml")


def turn(vertices, normal):
    """Sum over vertices of ((v1 - v0) x (v2 - v1)) . normal: > 0 counter-clockwise about it."""
    v = np.asarray(vertices)
    return np.array([np.cross(v[(k + 1) % len(v)] - v[k], v[(k + 2) % len(v)] - v[(k + 1) % len(v)])
                     @ normal for k in range(len(v))])


def test_planar_grid_marks_plate_and_ids():
    target = scenario({"preset": "planar_grid", "rows": 2, "columns": 3, "spacing_m": 0.05,
                       "margin_m": 0.015}).target
    (part,) = target.parts
    expected = [(-0.05, -0.025), (0.0, -0.025), (0.05, -0.025),
                (-0.05, 0.025), (0.0, 0.025), (0.05, 0.025)]
    assert [m.id for m in part.marks] == [1, 2, 3, 4, 5, 6]
    np.testing.assert_allclose([m.p_TM_m for m in part.marks],
                               [(x, y, 0.0) for x, y in expected], atol=1e-15)
    assert part.normal_T == (0.0, 0.0, -1.0) and part.name == "plate"
    assert target.reference_part == "plate" and target.mark_radius_m == 0.005
    corners = {(round(x, 9), round(y, 9), z) for x, y, z in part.plate_T_m}
    assert corners == {(sx * 0.065, sy * 0.04, 0.0) for sx in (-1, 1) for sy in (-1, 1)}
    assert np.all(turn(part.plate_T_m, [0, 0, -1]) > 0)


def test_planar_grid_mark_1_at_the_top_left_of_a_camera_on_minus_z():
    s = scenario({"preset": "planar_grid", "rows": 3, "columns": 3, "spacing_m": 0.06})
    uv = s.desired_image()  # X_TD: on -z_T, the axes of T
    assert np.argmin(uv.sum(axis=1)) == 0 and np.argmax(uv.sum(axis=1)) == 8
    np.testing.assert_allclose(uv[4], [320.0, 240.0])
    np.testing.assert_allclose(uv[2] - uv[0], [2 * 800 * 0.06 / 0.5, 0.0])


BOX = {"preset": "box", "size_m": [0.2, 0.16, 0.12], "spacing_m": 0.06,
       "faces": ["front", "left", "right", "top", "bottom"]}
NORMALS = {"front": (0, 0, -1), "left": (-1, 0, 0), "right": (1, 0, 0), "top": (0, -1, 0),
           "bottom": (0, 1, 0)}
# the plane of each face: normal . p = offset (the box spans x +-0.1, y +-0.08, z 0..0.12)
OFFSETS = {"front": 0.0, "left": 0.1, "right": 0.1, "top": 0.08, "bottom": 0.08}


def test_box_faces_normals_planes_and_vertices():
    from ivs_drake.scenario.typed_yaml import from_data
    from ivs_drake.scenario.types import Target
    target = from_data(Target, BOX)  # a box seen from everywhere: no pose sees it all
    assert [p.name for p in target.parts] == list(NORMALS)
    assert target.reference_part == "front"
    assert [m.id for p in target.parts for m in p.marks] == list(range(1, 21))
    box_corners = {(x, y, z) for x in (-0.1, 0.1) for y in (-0.08, 0.08) for z in (0.0, 0.12)}
    for part in target.parts:
        n = np.array(NORMALS[part.name], dtype=float)
        np.testing.assert_array_equal(part.normal_T, n)
        V, M = np.array(part.plate_T_m), np.array([m.p_TM_m for m in part.marks])
        np.testing.assert_allclose(V @ n, OFFSETS[part.name], atol=1e-15)
        np.testing.assert_allclose(M @ n, OFFSETS[part.name], atol=1e-15)
        assert {tuple(np.round(v, 9)) for v in V} <= box_corners and len(V) == 4
        assert np.all(turn(V, n) > 0)  # counter-clockwise about the outward normal
        # a 2 x 2 grid 6 cm apart centred on the face
        centre = V.mean(axis=0)
        np.testing.assert_allclose(M.mean(axis=0), centre, atol=1e-15)
        gaps = sorted(np.linalg.norm(a - b) for a, b in itertools.combinations(M, 2))
        np.testing.assert_allclose(gaps, [0.06] * 4 + [0.06 * np.sqrt(2)] * 2)
    for a, b in itertools.combinations(target.parts, 2):
        assert np.dot(a.normal_T, b.normal_T) in (0.0, -1.0)  # at right angles, or opposite


def test_box_default_faces_seen_from_the_front_left_top():
    s = scenario({"preset": "box", "size_m": [0.2, 0.16, 0.12]},
                 X_TD={"look_at": {"eye_m": [-0.3, -0.3, -0.3], "target_m": [0, 0, 0.06]}},
                 X_TC={"look_at": {"eye_m": [-0.36, -0.24, -0.34], "target_m": [0, 0, 0.06]}},
                 d_star=0.3)
    assert s.part_names() == ["front", "left", "top"] and len(s.mark_ids()) == 12
    assert s.d_star_m() == pytest.approx(0.3)
    # the marks behind the front's plane are guarded against it: those of left and top
    assert {(m, p) for m, p in s.guarded_pair_names() if p == "front"} == \
        {(m, "front") for m in range(5, 13)}


def test_paper_preset_is_paper_yamls_target():
    paper = load_scenario("paper")
    s = scenario({"preset": "paper"}, X_TD=paper.to_dict()["poses"]["X_TD"],
                 X_TC=paper.to_dict()["poses"]["X_TC_initial"])
    assert s.target == paper.target


BAD = [
    ({"preset": "grid"}, r"target\.preset: must be one of 'planar_grid', 'box', 'paper'"),
    ({"preset": "planar_grid"}, (r"target: missing required keys: target\.rows, "
                                 r"target\.columns, target\.spacing_m$")),
    ({"preset": "planar_grid", "rows": 1, "columns": 5, "spacing_m": 0.05},
     r"target\.rows: must be in \[2, 20\]"),
    ({"preset": "planar_grid", "rows": 2, "columns": 10**6, "spacing_m": 0.05},
     r"target\.columns: must be in \[2, 20\]"),
    ({"preset": "planar_grid", "rows": 2, "columns": 2, "spacing_m": 0.009},
     r"target\.spacing_m: must be >= a mark's diameter"),
    ({"preset": "planar_grid", "rows": 2, "columns": 2, "spacing_m": 1e300},
     r"target\.spacing_m: must be in \(0, 10\] m"),
    ({"preset": "planar_grid", "rows": 2, "columns": 2, "spacing_m": 0.05, "margin_m": 0.004},
     r"target\.margin_m: must be in \[mark_radius_m, 10\] m"),
    ({"preset": "planar_grid", "rows": 2, "columns": 2, "spacing_m": 0.05, "colour": "red"},
     r"target\.colour: unknown key"),
    ({"preset": "paper", "rows": 2}, r"target\.rows: unknown key"),
    ({"preset": "box", "size_m": [0.2, 0.16, 0.04]},
     (r"target\.faces\[1\]: the 2 x 2 grid of marks \(0\.06 x 0\.06 m with the disks\) does "
      r"not fit on the left face \(0\.16 x 0\.04 m\)")),
    ({"preset": "box", "size_m": [0.2, 0.16, 0.1], "faces": ["front", "front"]},
     r"target\.faces\[1\]: repeats face 'front'"),
    ({"preset": "box", "size_m": [0.2, 0.16, 0.1], "faces": ["left", "top"]},
     r"target\.reference_part: must be one of the faces \['left', 'top'\]"),
    ({"preset": "box", "size_m": [0.2, 0.16, 0.1], "faces": ["back"]}, r"target\.faces\[0\]: "),
    ({"preset": "box", "size_m": [0.2, -0.16, 0.1]}, r"target\.size_m\[1\]: must be in \(0, 10\]"),
]


@pytest.mark.parametrize(("target", "pattern"), BAD)
def test_bad_presets_name_the_field(target, pattern):
    with pytest.raises(ValueError, match=r"^t\.yaml: " + pattern):
        scenario(copy.deepcopy(target))
