"""The target's and the poses' types: look-at poses against rotations built independently
(scipy), and degenerate targets refused at load with the field path and the mark ids."""

import copy
import json

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from ivs_drake.scenario import load_scenario, scenario_from_dict
from ivs_drake.scenario.types import CameraConfig, LookAt, PinholeCameraConfig

K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def paper_data():
    return load_scenario("paper").to_dict()


def load(data, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(json.loads(json.dumps(data, default=lambda a: np.asarray(a).tolist()))))
    return load_scenario(path)


def pixel(X_AC, p_A):
    p_C = X_AC[:3, :3].T @ (np.asarray(p_A, dtype=float) - X_AC[:3, 3])
    return (K @ p_C)[:2] / p_C[2]


# ---------------------------------------------------------------- look-at
def test_look_at_along_plus_z_is_the_frame_rolled_about_z():
    for roll_deg in (0.0, 30.0, -100.0):
        X = LookAt((0.1, 0.2, -0.5), (0.1, 0.2, 1.0), roll_deg).X()
        expected = Rotation.from_euler("z", roll_deg, degrees=True).as_matrix()
        np.testing.assert_allclose(X[:3, :3], expected, atol=1e-12)
        np.testing.assert_array_equal(X[:3, 3], [0.1, 0.2, -0.5])


@pytest.mark.parametrize("eye", [(-0.3, -0.25, -0.4), (0.5, 0.1, 0.2), (0.0, 0.4, 0.01)])
def test_look_at_points_the_axis_at_the_target_with_up_up_and_the_roll(eye):
    target, up = np.array([0.02, -0.01, 0.05]), np.array([0.0, -1.0, 0.0])
    X0 = LookAt(eye, tuple(target)).X()
    z = (target - eye) / np.linalg.norm(target - eye)
    np.testing.assert_allclose(X0[:3, 2], z, atol=1e-12)  # optical axis through the target
    np.testing.assert_allclose(pixel(X0, target), [320.0, 240.0], atol=1e-9)
    assert abs(X0[:3, 0] @ up) < 1e-12  # no roll: the image's rows are level
    above = pixel(X0, target + 0.01 * up)  # a point "up" of the target is straight above it
    assert above[1] < 240.0 and abs(above[0] - 320.0) < 1e-9
    for roll_deg in (35.0, 90.0):
        X = LookAt(eye, tuple(target), roll_deg).X()
        turned = Rotation.from_rotvec(np.radians(roll_deg) * z).as_matrix() @ X0[:3, :3]
        np.testing.assert_allclose(X[:3, :3], turned, atol=1e-12)
    # rolled 90 deg (x toward y), "up" appears to the left of the centre
    assert pixel(LookAt(eye, tuple(target), 90.0).X(), target + 0.01 * up)[0] < 320.0


def test_look_at_poses_load_and_write_back_explicit(paper_data, tmp_path):
    data = copy.deepcopy(paper_data)
    eye, target = [0.03, 0.01, -0.5000002], [0.03, 0.01, 0.2]
    data["poses"]["X_TD"] = {"look_at": {"eye_m": eye, "target_m": target}}
    scenario = load(data, tmp_path)
    assert scenario == load_scenario("paper")  # paper's X_TD is that look-at
    eye, target, up = (-0.27, 0.53, -0.41), (0.0, 0.02, 0.06), (0.3, -1.0, 0.1)
    data["poses"]["X_TC_initial"] = {"look_at": {"eye_m": eye, "target_m": target,
                                                 "roll_deg": 70.0, "up_A": up}}
    scenario = load(data, tmp_path)
    np.testing.assert_allclose(scenario.X_TC_initial(), LookAt(eye, target, 70.0, up).X(),
                               atol=1e-12)
    written = scenario.to_dict()["poses"]["X_TC_initial"]
    assert set(written) == {"translation_m", "thetau_rad"}
    assert load(scenario.to_dict(), tmp_path) == scenario


BAD_LOOK_AT = [
    ({"eye_m": [0, 0, -0.5], "target_m": [0, 0, -0.5]},
     r"poses\.X_TD\.look_at\.target_m: must differ from eye_m"),
    ({"eye_m": [0, 0, -0.5], "target_m": [0, 1, -0.5]},
     r"poses\.X_TD\.look_at\.up_A: \(0\.0, -1\.0, 0\.0\) is parallel to the viewing"),
    ({"eye_m": [0, 0, -0.5], "target_m": [0, 0, 0], "up_A": [0, 0, 0]},
     r"poses\.X_TD\.look_at\.up_A: must not be zero"),
    ({"eye_m": [0, 0, -0.5], "target_m": [0, 0, 0], "roll_deg": 1e300},
     r"poses\.X_TD\.look_at\.roll_deg: must be in \[-360, 360\]"),
    ({"eye_m": [0, 0, -0.5]}, r"poses\.X_TD\.look_at\.target_m: missing required key"),
]


@pytest.mark.parametrize(("look_at", "pattern"), BAD_LOOK_AT)
def test_bad_look_at_names_the_field(paper_data, tmp_path, look_at, pattern):
    data = copy.deepcopy(paper_data)
    data["poses"]["X_TD"] = {"look_at": look_at}
    with pytest.raises(ValueError, match=r"bad\.yaml: " + pattern):
        load(data, tmp_path)


def test_look_at_and_translation_together_are_refused(paper_data, tmp_path):
    data = copy.deepcopy(paper_data)
    data["poses"]["X_TD"]["look_at"] = {"eye_m": [0, 0, -0.5], "target_m": [0, 0, 0]}
    with pytest.raises(ValueError, match=r"poses\.X_TD\.(translation_m|thetau_rad): unknown "
                                         r"key; expected one of \['look_at'\]"):
        load(data, tmp_path)


# ---------------------------------------------------------------- degenerate targets
def star(centre, e1, e2, radius, order):
    angles = 2 * np.pi * np.arange(5) / 5
    return [list(centre + radius * (np.cos(a) * e1 + np.sin(a) * e2)) for a in angles[order]]


def p1_axes(paper_data):
    n = np.array(paper_data["target"]["parts"][0]["normal_T"])
    e1 = np.cross(n, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.array(paper_data["target"]["parts"][0]["plate_T_m"]).mean(axis=0), e1, np.cross(n, e1)


def test_a_star_plate_is_refused_and_its_convex_pentagon_loads(paper_data, tmp_path):
    centre, e1, e2 = p1_axes(paper_data)
    data = copy.deepcopy(paper_data)
    data["target"]["parts"][0]["plate_T_m"] = star(centre, e1, e2, 0.12, [0, 2, 4, 1, 3])
    with pytest.raises(ValueError, match=r"bad\.yaml: target\.parts\[0\]\.plate_T_m: the plate "
                                         r"outline intersects itself \(it winds 2 times"):
        load(data, tmp_path)
    for order in ([0, 1, 2, 3, 4], [4, 3, 2, 1, 0]):  # the same vertices in order: a pentagon
        data["target"]["parts"][0]["plate_T_m"] = star(centre, e1, e2, 0.12, order)
        assert load(data, tmp_path).target.parts[0].plate_vertices().shape == (5, 3)


def test_a_bow_tie_plate_is_refused(paper_data, tmp_path):
    data = copy.deepcopy(paper_data)
    plate = data["target"]["parts"][0]["plate_T_m"]
    plate[1], plate[2] = plate[2], plate[1]
    with pytest.raises(ValueError, match=r"target\.parts\[0\]\.plate_T_m: the plate outline is "
                                         r"not strictly convex"):
        load(data, tmp_path)


def test_marks_closer_than_a_diameter_are_refused_with_their_ids(paper_data, tmp_path):
    data = copy.deepcopy(paper_data)
    marks = data["target"]["parts"][0]["marks"]
    edge = np.subtract(marks[2]["p_TM_m"], marks[1]["p_TM_m"])  # P1's right side, on the plate
    inward = edge / np.linalg.norm(edge)
    marks[2]["p_TM_m"] = marks[1]["p_TM_m"] + 0.0099 * inward  # mark 3 moved by mark 2
    with pytest.raises(ValueError, match=r"bad\.yaml: target\.parts\[0\]\.marks\[2\]\.p_TM_m: "
                                         r"mark 3 is 9\.9 mm from mark 2: mark centres must be at "
                                         r"least a mark's diameter \(10 mm\) apart"):
        load(data, tmp_path)
    marks[2]["p_TM_m"] = marks[1]["p_TM_m"] + 0.0101 * inward  # a diameter apart: not refused
    assert load(data, tmp_path).p_TM()[2] == pytest.approx(marks[2]["p_TM_m"])


def test_marks_of_two_faces_closer_than_a_diameter_are_refused(paper_data, tmp_path):
    data = copy.deepcopy(paper_data)
    # a 10 cm cube, the 2 x 2 grids at 5 mm from the edges: marks 1 (front) and 5 (left)
    # are 5 sqrt(2) = 7.07 mm apart across the front-left edge
    data["target"] = {"preset": "box", "size_m": [0.1, 0.1, 0.1], "spacing_m": 0.09,
                      "faces": ["front", "left"]}
    with pytest.raises(ValueError, match=r"target\.parts\[1\]\.marks\[0\]\.p_TM_m: mark 5 is "
                                         r"7\.07 mm from mark 1"):
        load(data, tmp_path)


def test_an_absurd_coplanarity_tolerance_is_refused(paper_data, tmp_path):
    corners = np.concatenate([p["plate_T_m"] for p in paper_data["target"]["parts"]])
    size = np.linalg.norm(corners.max(axis=0) - corners.min(axis=0))  # 0.492 m
    data = copy.deepcopy(paper_data)
    data["target"]["coplanarity_tol_m"] = 0.05 * size * 0.999
    load(data, tmp_path)
    for tol in (0.05 * size * 1.001, 1e300):
        data["target"]["coplanarity_tol_m"] = tol
        with pytest.raises(ValueError, match=r"bad\.yaml: target\.coplanarity_tol_m: must be <= "
                                             rf"5% of the target's size \({size:.4g} m"):
            load(data, tmp_path)


def _reference_only(paper_data, n_ref, n_others):
    """paper with P1 keeping n_ref marks and P2 n_others (P3 removed), ids renumbered."""
    data = copy.deepcopy(paper_data)
    p1, p2, _ = data["target"]["parts"]
    p1["marks"], p2["marks"] = p1["marks"][:n_ref], p2["marks"][:n_others]
    data["target"]["parts"] = [p1, p2] if n_others else [p1]
    for k, mark in enumerate(p1["marks"] + p2["marks"] * bool(n_others)):
        mark["id"] = k + 1
    data["planner"]["guarded_pairs"] = "auto"
    return data


def test_the_reference_plane_needs_what_the_homography_needs(paper_data, tmp_path):
    with pytest.raises(ValueError, match=r"bad\.yaml: target\.reference_part: the reference "
                                         r"plane P1 has 3 marks \(\[1, 2, 3\]\) and 4 are off it: "
                                         r"the homography needs >= 4 marks on it, or 3 and >= 5 "):
        load(_reference_only(paper_data, 3, 4), tmp_path)
    with pytest.raises(ValueError, match=r"target\.reference_part: the reference plane P1 has 2 "):
        load(_reference_only(paper_data, 2, 4), tmp_path)
    assert len(load(_reference_only(paper_data, 4, 0), tmp_path).mark_ids()) == 4  # planar: 4
    data = _reference_only(paper_data, 3, 4)  # 3 on P1 and 5 off it: the linearized algorithm
    p2 = data["target"]["parts"][1]
    p2["marks"].append({"id": 8, "p_TM_m": np.mean(p2["plate_T_m"], axis=0).tolist()})  # on P2's plane
    assert load(data, tmp_path).reference_indices().tolist() == [0, 1, 2]


def test_the_camera_section_is_a_pinhole_camera_config_under_both_names():
    """The camera section's class is not named like pydrake's CameraConfig; scripts that
    import the old name get the same class, and a bad section is refused naming it."""
    paper = load_scenario("paper")
    assert CameraConfig is PinholeCameraConfig
    assert type(paper.camera) is PinholeCameraConfig
    data = paper.to_dict()
    data["camera"] = []
    with pytest.raises(ValueError, match=r"^x\.yaml: camera: must be a mapping of "
                                         r"PinholeCameraConfig fields, got list$"):
        scenario_from_dict(data, "x.yaml")
