"""Tests of ivs_drake.scenario: loading, round trip, validation, and the paper geometry.

Ground truth for the paper scenario is the prototype case's table (docs/method.md sec. 8) (millimetres, desired frame D)
with the design values of paper.yaml (P3 turned, new initial pose), projected here with an
independent pinhole model and scipy's rotation.
"""

import copy
import dataclasses
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from ivs_drake.scenario import (
    Scenario,
    builtin_scenarios,
    load_scenario,
    scenario_from_dict,
    with_overrides,
)

# the prototype case (docs/method.md sec. 8), desired camera frame D, millimetres (rounded to 0.1 mm); marks 9-11 of P3 as
# turned in paper.yaml (about their centroid).
MARKS_D_MM = np.array([
    (-78.9, -48.2, 484.1), (18.9, -51.1, 504.7), (18.9, 28.2, 515.9), (-78.9, 31.1, 495.3),
    (-199.4, -134.3, 689.5), (184.8, 124.3, 594.1), (72.8, 5.0, 626.6), (-189.5, 129.3, 659.6),
    (-68.1, 79.2, 592.4), (-3.1, 128.7, 553.2), (-41.2, 143.5, 611.1),
])
K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])
# paper.yaml's initial pose in D (a look-at plus a roll, found by a seeded search).
P_DC = np.array([-0.30304187687513573, 0.5237804902178096, 0.08751537699787337])
THETAU_DC = np.array([0.8340223175004494, 0.033448507803655575, 1.0695480542850075])


@pytest.fixture(scope="module")
def paper() -> Scenario:
    return load_scenario("paper")


def pinhole(p_C):
    uvw = p_C @ K.T
    return uvw[:, :2] / uvw[:, 2:]


def margin(uv):
    return np.min(np.column_stack([uv[:, 0], 640 - uv[:, 0], uv[:, 1], 480 - uv[:, 1]]), axis=1)


def polygon_distance(point, vertices):
    """Signed distance of a 2D point to a convex polygon (negative inside)."""
    hull = vertices[ConvexHull(vertices).vertices]
    a, b = hull, np.roll(hull, -1, axis=0)
    t = np.clip(np.sum((point - a) * (b - a), axis=1) / np.sum((b - a) ** 2, axis=1), 0, 1)
    dist = np.min(np.linalg.norm(point - (a + t[:, None] * (b - a)), axis=1))
    cross = (b - a)[:, 0] * (point - a)[:, 1] - (b - a)[:, 1] * (point - a)[:, 0]
    return -dist if np.all(cross > 0) else dist


def segment_hits_polygon(o, m, vertices, normal):
    """Does the open segment o -> m cross the planar convex polygon?"""
    c = vertices.mean(axis=0)
    denom = (m - o) @ normal
    if abs(denom) < 1e-12:
        return False
    s = ((c - o) @ normal) / denom
    if not 1e-9 < s < 1 - 1e-9:
        return False
    x = o + s * (m - o)
    edges = np.roll(vertices, -1, axis=0) - vertices
    side = np.cross(edges, x - vertices) @ normal
    return bool(np.all(side > 0) or np.all(side < 0))


# ---------------------------------------------------------------- loading and API
def test_builtin_and_api(paper):
    assert "paper" in builtin_scenarios()
    assert paper.mark_ids() == list(range(1, 12))
    assert paper.p_TM().shape == (11, 3)
    assert paper.part_names() == ["P1", "P2", "P3"]
    assert paper.mark_part_index().tolist() == [0] * 4 + [1] * 4 + [2] * 3
    assert [p.tolist() for p in paper.part_points()] == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10]]
    assert paper.reference_part_index() == 0
    assert paper.reference_indices().tolist() == [0, 1, 2, 3]
    assert paper.guarded_pair_indices() == [(j, 0) for j in range(4, 11)]
    assert [V.shape for V, _ in paper.plates()] == [(4, 3), (4, 3), (3, 3)]
    np.testing.assert_array_equal(paper.camera.intrinsics().K, K)
    assert paper.camera.period_s == 0.04
    assert paper.planner.potentials == "both" and paper.control.law == "planned"
    assert paper.planner.gamma == 1e4 and paper.planner.eps == 0.01
    np.testing.assert_allclose(paper.X_TD()[:3, :3], np.eye(3), atol=1e-15)  # pure translation


def test_round_trip(paper, tmp_path):
    path = tmp_path / "copy.yaml"
    path.write_text(paper.to_yaml())
    again = load_scenario(path)
    assert again == paper
    assert again.to_dict() == paper.to_dict()
    assert scenario_from_dict(yaml.safe_load(paper.to_yaml())) == paper


def test_no_pydrake_import():
    code = "import sys, ivs_drake.scenario; assert 'pydrake' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_overrides_and_replace(paper):
    changed = with_overrides(paper, **{"planner.gamma": 3e3, "target.parts.0.name": "P1"})
    assert changed.planner.gamma == 3e3 and changed.target == paper.target
    with pytest.raises(ValueError, match=r"planner\.gamma: must be > 0"):
        with_overrides(paper, **{"planner.gamma": -1.0})
    with pytest.raises(ValueError, match=r"no field .planner\.gama."):
        with_overrides(paper, **{"planner.gama": 1.0})
    with pytest.raises(ValueError, match="gamma: must be > 0"):
        dataclasses.replace(paper.planner, gamma=0.0)
    new = dataclasses.replace(paper, planner=dataclasses.replace(paper.planner, chi=300.0))
    assert new.planner.chi == 300.0
    assert not paper.truth.label_image  # occlusion ray-cast unless the label image is asked
    assert with_overrides(paper, **{"truth.label_image": True}).truth.label_image
    with pytest.raises(ValueError, match="label_image: must be a bool, got 1"):
        dataclasses.replace(paper.truth, label_image=1)


# ---------------------------------------------------------------- bad input
def _set(data, dotted, value):
    *head, last = dotted.split(".")
    for key in head:
        data = data[int(key)] if isinstance(data, list) else data[key]
    if value is KeyError:
        del data[last]
    elif isinstance(data, list):
        data[int(last)] = value
    else:
        data[last] = value


P1_MARK1 = [-0.0489, -0.0382, -0.0158649]
BAD = [
    ("foo", 1, r"foo: unknown key"),
    ("d_star_estimate_m", KeyError, r"d_star_estimate_m: missing required key"),
    ("planner.max_steps", "many", r"planner\.max_steps: must be an integer"),
    ("camera.fx_px", True, r"camera\.fx_px: must be a number"),
    ("camera.width_px", 640.0, r"camera\.width_px: must be an integer"),
    ("poses.X_TD.translation_m", [0.0, 0.0], r"poses\.X_TD\.translation_m: must hold 3"),
    ("planner.potentials", "some", r"planner\.potentials: must be one of"),
    ("planner.gamma", -1, r"planner\.gamma: must be > 0, got -1"),
    ("planner.chi", 0, r"planner\.chi: must be > 0"),
    ("planner.eps", 0, r"planner\.eps: must be > 0"),
    ("planner.alpha_px", -40, r"planner\.alpha_px: must be > 0"),
    ("planner.xi_px", 0, r"planner\.xi_px: must be > 0"),
    ("planner.alpha_px", 240, r"planner\.alpha_px: must be < half the image"),
    ("planner.divergence_factor", 1, r"planner\.divergence_factor: must be > 1"),
    ("planner.stall.window_steps", 0, r"planner\.stall\.window_steps: must be > 0"),
    ("planner.escape.max_attempts", -1, r"planner\.escape\.max_attempts: must be >= 0, got -1"),
    ("planner.max_halvings", -1, r"planner\.max_halvings: must be >= 0"),
    ("planner.max_step_growth", 0.5, r"planner\.max_step_growth: must be in \[1, 100\]"),
    ("planner.global_stage.method", "prm", r"planner\.global_stage\.method: must be one of"),
    ("control.lambda_per_s", -5, r"control\.lambda_per_s: must be > 0"),
    ("control.timeout_s", 0, r"control\.timeout_s: must be > 0"),
    ("camera.period_s", 0, r"camera\.period_s: must be > 0"),
    ("camera.fx_px", 0, r"camera\.fx_px: must be > 0"),
    ("camera.fy_px", float("nan"), r"camera\.fy_px: must be finite"),
    ("d_star_estimate_m", 0, r"d_star_estimate_m: must be > 0"),
    ("noise_px", -1, r"noise_px: must be in \[0, 10\] px, got -1"),
    # values that passed validation and then crashed or hung a run
    ("noise_seed", -1, r"noise_seed: must be >= 0, got -1"),
    ("noise_seed", 2**64, r"noise_seed: must fit in 64 bits"),
    ("noise_px", 1e300, r"noise_px: must be in \[0, 10\] px"),
    ("camera.width_px", 10**6, r"camera\.width_px: must be <= 4096 px, got 1000000"),
    ("camera.height_px", 10**6, r"camera\.height_px: must be <= 4096 px"),
    ("camera.period_s", 1e6, r"camera\.period_s: must be in \[0\.001, 1\] s"),
    ("camera.period_s", 1e-12, r"camera\.period_s: must be in \[0\.001, 1\] s"),
    ("camera.fx_px", 1e-300, (r"camera\.fx_px: gives a field of view of 180 deg across the "
                              r"640 px image; it must be in \[1, 170\] deg")),
    ("camera.fy_px", 1e9, r"camera\.fy_px: gives a field of view of 2\.75e-05 deg"),
    ("truth.focal_scale", 1e300, r"truth\.focal_scale: must be in \[0\.5, 2\], got 1e\+300"),
    ("truth.focal_scale", 1e-300, r"truth\.focal_scale: must be in \[0\.5, 2\]"),
    ("truth.principal_point_offset_px", [1e300, 0.0],
     r"truth\.principal_point_offset_px\[0\]: must be within half the image \(320 px\)"),
    ("truth.mount_offset_m", [1e300, 0.0, 0.0], r"truth\.mount_offset_m: .* must be <= 1 m"),
    ("control.converged_error_px", 1e9,
     r"control\.converged_error_px: must be <= 24 px \(5% of the image's 480 px\)"),
    ("control.timeout_s", 1e300, r"control\.timeout_s: must be <= 3600 s"),
    ("control.converged_hold_s", 1e300, r"control\.converged_hold_s: must be < timeout_s"),
    ("d_star_estimate_m", 1e300,
     r"d_star_estimate_m: must be within a factor 10 of the true d\* \(0\.4919 m\)"),
    ("d_star_estimate_m", 1e-300, r"d_star_estimate_m: must be within a factor 10"),
    ("robot.damping", 1e300, r"robot\.damping: must be <= 1"),
    ("robot.ik_max_iters", 10**12, r"robot\.ik_max_iters: must be <= 10000"),
    ("robot.plant_time_step_s", 1e-7, r"robot\.plant_time_step_s: must be >= 0\.0001 s"),
    ("robot.joint_kp_per_s2", 0, r"robot\.joint_kp_per_s2: must be > 0"),
    ("robot.joint_kd_per_s", -1, r"robot\.joint_kd_per_s: must be > 0"),
    ("robot.joint_kd_per_s", 300, (r"robot\.joint_kp_per_s2: with joint_kd_per_s 300 and "
                                   r"plant_time_step_s 0\.004: kp dt\^2 \+ 2 kd dt must be <= 2")),
    ("robot.gravity_compensation", 1, r"robot\.gravity_compensation: must be a bool"),
    ("truth.label_image", "yes", r"truth\.label_image: must be a bool"),
    ("robot.arm_model", "hydraulic", r"robot\.arm_model: must be one of"),
    ("planner.gamma", 10**400, r"planner\.gamma: must be finite"),
    ("planner.gamma", "x" * 100000, r"planner\.gamma: must be a number, got str 'x+\.\.\.x+'$"),
    ("target.reference_part", "P" * 100000, r"target\.reference_part: unknown part 'P+\.\.\.P+'"),
    ("target.mark_radius_m", 0, r"target\.mark_radius_m: must be > 0"),
    ("target.reference_part", "P9", r"target\.reference_part: unknown part"),
    ("target.parts.0.marks.2.p_TM_m", [0.0489, 0.0382, 0.0208649],
     r"target\.parts\[0\]\.marks\[2\]\.p_TM_m: mark 3 is .* off the plane"),
    ("target.parts.0.marks.0.p_TM_m", [1.3 * v for v in P1_MARK1],
     r"target\.parts\[0\]\.marks\[0\]\.p_TM_m: mark 1's disk is not inside the plate"),
    ("target.parts.0.plate_T_m.0", [0.0606378, 0.0533313, 0.0055204 + 0.01],
     r"target\.parts\[0\]\.plate_T_m\[0\]: off the plane"),
    ("target.parts.1.marks.0.id", 1, r"target\.parts\[1\]\.marks\[0\]\.id: duplicate mark id 1"),
    ("target.parts.1.name", "P1", r"target\.parts\[1\]\.name: duplicate part name"),
    ("target.parts.2.normal_T", [0.0, 0.0, 2.0], r"target\.parts\[2\]\.normal_T: must be a unit"),
    ("planner.guarded_pairs.0", [42, "P1"], r"planner\.guarded_pairs\[0\]: unknown mark id 42"),
    ("planner.guarded_pairs.0", [5, "P9"], r"planner\.guarded_pairs\[0\]: unknown part 'P9'"),
    ("planner.guarded_pairs.0", [2, "P1"], r"planner\.guarded_pairs\[0\]: mark 2 belongs to"),
    ("planner.guarded_pairs.0", [5], r"planner\.guarded_pairs\[0\]: must hold 2 items"),
    ("poses.X_TD.translation_m", [0.3, 0.01, -0.5], r"poses\.X_TD: marks .* outside the image"),
    ("poses.X_TD.thetau_rad", [0.0, np.pi, 0.0], r"poses\.X_TD: marks .* behind the camera"),
    ("poses.X_TC_initial.thetau_rad", [0.0, np.pi, 0.0],
     r"poses\.X_TC_initial: marks .* behind the camera"),
    ("poses.X_TD.thetau_rad", [0.0, 4.0, 0.0], r"poses\.X_TD\.thetau_rad: theta .* <= pi"),
    ("target.parts.2.normal_T", [0.6876829012456406, -0.4526132377467923, 0.5676561321352428],
     r"poses\.X_TD: the camera sees the back of P3"),
    # values that loaded and then overflowed, hung or crashed a run or a preview
    ("control.lambda_per_s", 1e300, (r"control\.lambda_per_s: must be < 2 / camera\.period_s "
     r"= 50 1/s \(the command is held a frame")),
    ("control.lambda_per_s", 50.0, r"control\.lambda_per_s: must be < 2 / camera\.period_s"),
    ("planner.eps", 1e-300, r"planner\.eps: must be in \[0\.0001, 1\] \(Y units\), got 1e-300"),
    ("planner.eps", 2.0, r"planner\.eps: must be in \[0\.0001, 1\]"),
    ("planner.max_steps", 2**62, r"planner\.max_steps: must be <= 1000000, got 4611686018427387904"),
    ("planner.max_halvings", 2**62, r"planner\.max_halvings: must be <= 64"),
    ("planner.alpha_px", 10.0, (r"planner\.alpha_px: must be > constraints\.border_margin_px \("
     r"the visibility potential's wall stands there: 10 px\), got 10")),
    ("planner.global_stage.smoothing_passes", 2**62,
     r"planner\.global_stage\.smoothing_passes: must be finite and >= 0 and <= 1000, got 4611"),
    ("planner.global_stage.shortcut_attempts", 2**62,
     r"planner\.global_stage\.shortcut_attempts: must be finite and >= 0 and <= 10000"),
    ("planner.global_stage.max_iterations", 10**7,
     r"planner\.global_stage\.max_iterations: must be finite and >= 1 and <= 100000"),
    ("planner.global_stage.step", 1e-300,
     r"planner\.global_stage\.step: must be finite and >= 0\.01 and <= 10\.0, got 1e-300"),
    ("name", "a\x1b[2Jb\x07", (r"name: must hold printable characters only, got 'a\\x1b\[2Jb"
     r"\\x07' \(the character '\\x1b'\)$")),
    ("name", "two\nlines", r"name: must hold printable characters only, got 'two\\nlines'"),
    ("name", "", r"name: must not be empty, got ''$"),
    ("name", "x" * 65, r"name: must be at most 64 characters, got 65: 'x+"),
    ("target.parts.1.name", "P\u202e2", (r"target\.parts\[1\]\.name: must hold printable "
     r"characters only, got 'P\\u202e2'")),
    ("target.parts.1.marks.3.p_TM_m", [-0.1694, -0.1243, 0.1894998],
     r"target\.parts\[1\]\.marks\[3\]\.p_TM_m: mark 8 is 0 mm from mark 5"),
    ("robot.X_WBase.translation_m", [1e300, 0.0, 0.3], (r"robot\.X_WBase\.translation_m: must "
     r"be within 10 m of the world's origin \(the arm reaches less than a metre\)")),
    ("robot.X_WT.translation_m", [0.0, 10.5, 0.2], r"robot\.X_WT\.translation_m: must be within"),
    ("robot.base_search_radii_m", [0.5, 1e300],
     r"robot\.base_search_radii_m: must be a non-empty list of numbers in \(0, 10\] m"),
    ("robot.base_search_azimuth_step_deg", 1e-300, (r"robot\.base_search_azimuth_step_deg: "
     r"with 3 radii and 1 heights the search would grade 1\.08e\+303 cells; at most 1000")),
]


@pytest.mark.parametrize(("field", "value", "pattern"), BAD)
def test_bad_input_names_file_and_field(paper, tmp_path, field, value, pattern):
    data = copy.deepcopy(paper.to_dict())
    _set(data, field, value)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"bad\.yaml: " + pattern):
        load_scenario(path)


def test_plate_not_convex(paper, tmp_path):
    data = paper.to_dict()
    plate = data["target"]["parts"][0]["plate_T_m"]
    plate[0], plate[1] = plate[1], plate[0]
    path = tmp_path / "swap.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"swap\.yaml: target\.parts\[0\]\.plate_T_m: .*convex"):
        load_scenario(path)


def test_missing_or_unparsable_file(tmp_path):
    with pytest.raises(ValueError, match=r"nowhere\.yaml"):
        load_scenario(tmp_path / "nowhere.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [1, 2\n")
    with pytest.raises(ValueError, match=r"broken\.yaml: invalid YAML"):
        load_scenario(broken)
    notmap = tmp_path / "list.yaml"
    notmap.write_text("- 1\n")
    with pytest.raises(ValueError, match=r"list\.yaml: must be a mapping"):
        load_scenario(notmap)


def test_exponent_floats_without_dot(paper, tmp_path):
    text = paper.to_yaml().replace("gamma: 10000.0", "gamma: 3e3")
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    assert load_scenario(path).planner.gamma == 3000.0


def _on_plate_plane(part, x, y):
    """A point (x, y, z) of the plane of `part` (its plate's centroid, its normal)."""
    n, c = part.normal(), part.plate_vertices().mean(axis=0)
    return [x, y, float(c[2] - (n[0] * (x - c[0]) + n[1] * (y - c[1])) / n[2])]


@pytest.mark.parametrize("xy, on_line", [
    ([(-0.045, 0.0), (-0.015, 0.0), (0.015, 0.0), (0.045, 0.0)], "1, 2, 3, 4"),  # all four
    ([(-0.045, -0.04), (0.0, 0.0), (0.045, 0.04), (-0.045, 0.04)], "1, 2, 3"),  # three of four
])
def test_collinear_reference_marks_are_refused(paper, tmp_path, xy, on_line):
    """Accepted before, then every plan ended reconstruction_failed (a degenerate DLT)."""
    data = paper.to_dict()
    for mark, (x, y) in zip(data["target"]["parts"][0]["marks"], xy, strict=True):
        mark["p_TM_m"] = _on_plate_plane(paper.target.parts[0], x, y)
    path = tmp_path / "line.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=rf"line\.yaml: target\.parts\[0\]\.marks: marks "
                       rf"\[{on_line}\] of the reference plane P1 lie on a line"):
        load_scenario(path)
    xy[1] = (xy[1][0], xy[1][1] + 0.01)  # 1 cm off the line: accepted
    data["target"]["parts"][0]["marks"][1]["p_TM_m"] = _on_plate_plane(
        paper.target.parts[0], *xy[1])
    path.write_text(yaml.safe_dump(data))
    if on_line == "1, 2, 3":
        load_scenario(path)


def _refused(path, pattern, seconds=2.0):
    """load_scenario(path) raises a ValueError matching pattern, quickly, in one short line."""
    start = time.perf_counter()
    with pytest.raises(ValueError, match=pattern) as caught:
        load_scenario(path)
    assert time.perf_counter() - start < seconds
    message = str(caught.value)
    assert "\n" not in message and len(message.replace(str(path), "")) < 300, message
    assert path.name in message
    return message


def test_file_too_large_is_refused_fast(tmp_path):
    path = tmp_path / "big.yaml"
    with open(path, "wb") as file:
        file.truncate(50 * 2**20)  # 50 MB (of NUL bytes: never read)
    _refused(path, r"big\.yaml: the file is 50\.0 MB \(52428800 bytes\), larger than the 256 "
             r"KB limit", seconds=0.5)
    path.write_text("description: |\n" + "  x\n" * 100_000)  # 400 KB of valid YAML
    _refused(path, r"larger than the 256 KB limit", seconds=0.5)


def test_billion_laughs_is_refused_at_its_first_anchor(tmp_path):
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]" for a, b in zip("abcdefgh", "bcdefghi")]
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join(lines) + "\nname: *i\n")
    _refused(path, r"laughs\.yaml: invalid YAML: line 1, column 4: YAML anchors \(&name\) are "
             "not supported")
    path.write_text("name: *x\n")
    _refused(path, r"line 1, column 7: YAML aliases \(\*name\) are not supported")
    path.write_text("camera: {<<: {fx_px: 1}}\n")
    _refused(path, r"YAML merge keys \(<<\) are not supported")


@pytest.mark.parametrize("text", [
    "name: " + "[" * 20000 + "]" * 20000,
    "name: " + "{a: " * 20000 + "1" + "}" * 20000,
    "".join(" " * i + "a:\n" for i in range(200)),
])
def test_deep_nesting_is_a_value_error_not_a_recursion_error(tmp_path, text):
    path = tmp_path / "deep.yaml"
    path.write_text(text + "\n")
    _refused(path, r"deep\.yaml: invalid YAML: line \d+, column \d+: nested deeper than 32 "
             "levels")


def test_duplicate_keys_are_refused_with_the_key_and_the_file(paper, tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text(paper.to_yaml().replace("  gamma: 10000.0\n",
                                            "  gamma: 10000.0\n  gamma: 5.0\n"))
    _refused(path, r"dup\.yaml: invalid YAML: line \d+, column 3: duplicate key 'gamma'")
    path.write_text("name: a\nname: b\n")
    _refused(path, r"line 2, column 1: duplicate key 'name'")


@pytest.mark.parametrize("content, pattern", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", r"a binary file, not YAML text \(a NUL byte at offset 8\)"),
    (b"name: caf\xe9\n", r"not UTF-8 text \(byte 0xe9 at offset 9\)"),
    (b"name: a\x07\n", r"invalid YAML: .*special characters are not allowed"),
    (b"noise_seed: " + b"9" * 5000 + b"\n", r"invalid YAML: Exceeds the limit \(4300 digits\)"),
    (b"name: !!python/object:os.system ls\n", r"could not determine a constructor for the tag"),
    (b"? [1, 2]\n: 3\n", r"found unhashable key"),
    (b"a: 1\n---\nb: 2\n", r"but found another document"),
    (b"", r"empty\.yaml: must be a mapping of Scenario fields, got null"),
])
def test_binary_and_odd_files_are_named(tmp_path, content, pattern):
    path = tmp_path / "empty.yaml"
    path.write_bytes(content)
    _refused(path, pattern)


def test_messages_quote_values_cut_short(paper, tmp_path):
    data = paper.to_dict()
    data["camera"]["fx_px"] = list(range(10000))
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(data))
    _refused(path, r"camera\.fx_px: must be a number, got list \[0, 1, 2, 3, 4, 5, \.\.\.\]$")
    data["camera"]["fx_px"] = 800.0
    data["planner"]["potentials"] = "some" * 10000
    path.write_text(yaml.safe_dump(data))
    _refused(path, r"planner\.potentials: must be one of .*, got 'somesome.*\.\.\.")
    path.write_text("x" * 2000 + ": 1\n")
    _refused(path, r"invalid YAML")  # PyYAML: a simple key is at most 1024 characters
    path.write_text(f"? {'k' * 5000}\n: 1\n")
    _refused(path, r"long\.yaml: 'k+\.\.\.k+': unknown key")
    path.write_text(paper.to_yaml().replace("noise_seed: 0\n", f"noise_seed: 0b{'1' * 20000}\n"))
    _refused(path, r"noise_seed: must fit in 64 bits, got <an int of 20000 bits>$")


def test_a_directory_and_a_device_are_named(tmp_path):
    _refused(tmp_path, r"cannot read the file \(Is a directory\)")
    for name, words in (("x" * 5000 + ".yaml", "cannot read the file (File name too long)"),
                        ("x" * 5000, "neither a built-in scenario"),
                        ("a\0b.yaml", "cannot read the file (embedded null byte)")):
        with pytest.raises(ValueError) as caught:
            load_scenario(tmp_path / name)
        assert words in str(caught.value) and len(str(caught.value)) < 300
    if Path("/dev/zero").exists():
        with pytest.raises(ValueError, match=r"/dev/zero: not a regular file \(a character "
                           r"device\): a scenario is read from a file only$"):
            load_scenario("/dev/zero")


def test_a_named_pipe_is_refused_at_once(tmp_path):
    """Opening a FIFO for reading waits for a writer: it blocked forever."""
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    outcome = []
    reader = threading.Thread(target=lambda: outcome.append(_error_of(load_scenario, fifo)),
                              daemon=True)
    reader.start()
    reader.join(timeout=10)
    if reader.is_alive():  # let it go before failing
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("load_scenario blocked on a named pipe")
    assert outcome == [(f"{fifo}: not a regular file (a named pipe): a scenario is read from a "
                       "file only")]


def test_a_file_named_like_a_builtin_is_read_rather_than_the_builtin(paper, tmp_path,
                                                                     monkeypatch):
    from ivs_drake.scenario import shadows_builtin

    monkeypatch.chdir(tmp_path)
    assert not shadows_builtin("paper") and load_scenario("paper").name == "paper"
    (tmp_path / "paper").mkdir()  # a folder (e.g. an --out) is not a scenario file
    assert not shadows_builtin("paper") and load_scenario("paper").name == "paper"
    (tmp_path / "paper").rmdir()
    (tmp_path / "paper").write_text(paper.to_yaml().replace("name: paper", "name: mine"))
    assert shadows_builtin("paper") and load_scenario("paper").name == "mine"
    assert not shadows_builtin("mine")


def test_control_characters_of_a_file_name_are_escaped(tmp_path):
    name = "a\x1b]0;owned\x07\nb.yaml"
    message = _error_of(load_scenario, tmp_path / name)
    assert "\x1b" not in message and "\n" not in message and "\x07" not in message
    assert "a\\x1b]0;owned\\x07\\nb.yaml: cannot read the file" in message, message


def _error_of(function, *args) -> str:
    try:
        function(*args)
    except ValueError as error:
        return str(error)
    return "no error"


# ---------------------------------------------------------------- paper geometry
def test_paper_marks_match_paper_case(paper):
    X_DT = np.linalg.inv(paper.X_TD())
    p_DM_mm = 1e3 * (paper.p_TM() @ X_DT[:3, :3].T + X_DT[:3, 3])
    np.testing.assert_allclose(p_DM_mm, MARKS_D_MM, atol=0.05 + 1e-6)  # the table's rounding
    np.testing.assert_allclose(paper.p_TM()[:4].mean(axis=0), 0.0, atol=1e-6)  # T at P1 centroid


def test_true_d_star_and_normal(paper):
    assert abs(paper.d_star_m() - 0.491913) < 1e-5
    np.testing.assert_allclose(paper.n_star_D(), [-0.207912, -0.136132, 0.968628], atol=1e-6)


def test_planes_and_plates(paper):
    grown_m = {"P1": 0.012, "P2": 0.020, "P3": 0.020}
    for part in paper.target.parts:
        X = np.array([m.p_TM_m for m in part.marks])
        normal = np.linalg.svd(X - X.mean(axis=0))[2][2]
        assert abs(abs(normal @ part.normal()) - 1) < 1e-6
        assert np.max(np.abs((X - X.mean(axis=0)) @ normal)) < 1e-3  # 1 mm tolerance
        V = part.plate_vertices()
        assert np.max(np.abs((V - X.mean(axis=0)) @ part.normal())) < 1e-3
        # Each mark's distance to the plate boundary, in the plane: the hull grown by g puts
        # the hull's marks at exactly g from the nearest edge.
        e1 = np.cross(part.normal(), [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        basis = np.array([e1, np.cross(part.normal(), e1)])
        depth = [-polygon_distance(x @ basis.T, V @ basis.T) for x in X]
        assert min(depth) == pytest.approx(grown_m[part.name], abs=1e-4)


def test_desired_image_is_a_safe_goal(paper):
    uv = pinhole(MARKS_D_MM / 1e3)
    np.testing.assert_allclose(paper.desired_image(), uv, atol=0.1)  # 0.05 mm rounding
    assert margin(uv).min() >= paper.planner.alpha_px
    hull_P1 = uv[:4]
    floor = paper.planner.xi_px + paper.planner.l_px
    for mark_id, part in paper.planner.guarded_pairs:
        assert part == "P1"
        assert polygon_distance(uv[mark_id - 1], hull_P1) >= floor


def test_initial_image(paper):
    R_DC = Rotation.from_rotvec(THETAU_DC).as_matrix()
    np.testing.assert_allclose(paper.X_DC_initial()[:3, :3], R_DC, atol=1e-12)
    np.testing.assert_allclose(paper.X_DC_initial()[:3, 3], P_DC, atol=1e-9)
    uv = pinhole((MARKS_D_MM / 1e3 - P_DC) @ R_DC)
    np.testing.assert_allclose(paper.initial_image(), uv, atol=0.2)
    assert abs(margin(uv).min() - 25.1) <= 0.1  # paper.yaml: every mark >= 25 px inside
    for j in range(4, 11):  # paper.yaml: the guarded marks >= 66.9 px from P1's hull
        assert polygon_distance(uv[j], uv[:4]) >= 66.9


@pytest.mark.parametrize("pose", ["X_TD", "X_TC_initial"])
def test_no_plate_hides_a_mark(paper, pose):
    """Ray casting: no plate of another part crosses the segment camera -> mark."""
    o = getattr(paper, pose)()[:3, 3]
    owner = paper.mark_part_index()
    for j, m in enumerate(paper.p_TM()):
        for i, (V, n) in enumerate(paper.plates()):
            if i != owner[j]:
                assert not segment_hits_polygon(o, m, V, n), (pose, j + 1, i)
