"""The time series of a run: every column is the run's log (poses and condition numbers
recomputed here by other means), the CSV and the npz hold the same numbers bit for bit,
docs/timeseries.md documents every column, and a folder without one is refused."""

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ivs_drake.core.interaction import interaction_matrix_pixels
from ivs_drake.report.timeseries import (
    SeriesError,
    pair_column,
    read_run_folder,
    read_series,
    run_series,
    write_series,
)
from ivs_drake.scenario import load_scenario, with_overrides
from ivs_drake.servo.ideal_loop import run_ideal

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper")


@pytest.fixture(scope="module")
def ideal(scenario):
    run = run_ideal(scenario, "planned", "both")
    return run, run_series(run, scenario, mode="ideal-loop", potentials="both")


@pytest.fixture(scope="module")
def drake(scenario):
    from ivs_drake.drake.run import run_drake

    run = run_drake(scenario, mode="ideal", controller="ibvs-mean")
    return run, run_series(run, scenario, mode="ideal", potentials=None)


def _thetau(R):
    return Rotation.from_matrix(R).as_rotvec()


def test_columns_are_the_log(scenario, ideal):
    run, series = ideal
    log, ids, c = run.log, scenario.mark_ids(), series.columns
    F = len(log["t_s"])
    assert series.frames == F > 100 and list(c)[:2] == ["frame", "t_s"]
    assert all(len(values) == F for values in c.values())
    np.testing.assert_array_equal(c["t_s"], log["t_s"])
    for j, i in enumerate(ids):
        np.testing.assert_array_equal(c[f"u_px_M{i}"], log["s"][:, j, 0])
        np.testing.assert_array_equal(c[f"v_star_px_M{i}"], log["s_star"][:, j, 1])
        np.testing.assert_array_equal(c[f"du_star_pxps_M{i}"], log["s_star_dot"][:, j, 0])
        np.testing.assert_array_equal(c[f"rho_star_M{i}"], log["rho_star"][:, j])
        np.testing.assert_array_equal(c[f"hidden_M{i}"], log["hidden"][:, j])
        np.testing.assert_array_equal(c[f"Z_m_M{i}"], log["depth_m"][:, j])
        np.testing.assert_allclose(c[f"error_px_M{i}"],
                                   np.hypot(*(log["s"][:, j] - run.s_goal[j]).T), rtol=1e-12)
    # the planned law's reference: s*(t) moves (ds*/dt != 0) while the path runs, rho* > 0
    assert np.abs(log["s_star_dot"]).max() > 10.0 and log["rho_star"].min() > 0
    np.testing.assert_array_equal(np.stack([c[n] for n in ("vx_mps", "wz_radps")], axis=1),
                                  log["T_c"][:, [0, 5]])
    assert c["status"][-1] == "converged" and set(c["status"][:-1]) == {"running"}
    k = scenario.guarded_pair_names().index((7, "P1"))
    np.testing.assert_array_equal(c[pair_column(7, "P1")], log["occlusion_distance_px"][:, k])
    assert "q1_rad" not in c  # the ideal loop has no arm


def test_poses_are_the_logged_camera_in_three_frames(scenario, ideal):
    run, series = ideal
    X_TC = np.tile(np.eye(4), (series.frames, 1, 1))
    X_TC[:, :3, :3], X_TC[:, :3, 3] = run.log["R_TC"], run.log["p_TC"]
    final = series.stack([f"{a}_DC_m" for a in "xyz"])[-1]
    assert np.linalg.norm(final) < 2e-3  # converged: at the desired pose
    # the paper's R_TD and R_WT are the identity: the log placed in frames that are not
    tilted = with_overrides(scenario, **{"poses.X_TD.thetau_rad": [0.03, -0.02, 0.3],
                                         "robot.X_WT.thetau_rad": [0.0, 0.3, 1.2]})
    series = run_series(run, tilted)
    X_WT = tilted.robot.X_WT.X()
    for frame, X in (("TC", X_TC), ("DC", np.linalg.inv(tilted.X_TD()) @ X_TC),
                     ("WC", X_WT @ X_TC)):
        pose = series.stack([f"{a}_{frame}_m" for a in "xyz"]
                            + [f"thetau{a}_{frame}_rad" for a in "xyz"])
        np.testing.assert_allclose(pose[:, :3], X[:, :3, 3], atol=1e-12)
        np.testing.assert_allclose(pose[:, 3:], _thetau(X[:, :3, :3]), atol=1e-9)


def test_condition_numbers_brute_force(scenario, ideal):
    run, series = ideal
    K = scenario.camera.intrinsics().K
    for k in range(0, series.frames, 37):
        L = interaction_matrix_pixels(run.log["s"][k], run.log["depth_m"][k], K)
        assert series.columns["cond_L"][k] == pytest.approx(np.linalg.cond(L), rel=1e-9)
        Z_star = run.log["rho_star"][k] * scenario.d_star_estimate_m
        L_star = interaction_matrix_pixels(run.log["s_star"][k], Z_star, K)
        assert series.columns["cond_L_star"][k] == pytest.approx(np.linalg.cond(L_star),
                                                                 rel=1e-9)


def test_drake_run_has_the_joints_and_no_reference_model(drake):
    run, series = drake
    c = series.columns
    np.testing.assert_array_equal(series.stack([f"q{i}_rad" for i in range(1, 7)]),
                                  run.log["q"])
    np.testing.assert_array_equal(c["qdot6_radps"], run.log["qdot"][:, 5])
    assert np.isnan(c["cond_L_star"]).all()  # classic IBVS tracks no plan
    assert series.info["plan"] is None and not series.has_plan
    np.testing.assert_array_equal(series.arrays["joint_limits_rad"], run.joint_limits_rad)


def _read_csv(path):
    with open(path, newline="") as stream:
        rows = list(csv.reader(stream))
    return rows[0], list(zip(*rows[1:]))


def test_csv_npz_and_memory_hold_the_same_numbers(tmp_path, ideal):
    _, series = ideal
    write_series(series, tmp_path)
    back = read_series(tmp_path)
    header, text = _read_csv(tmp_path / "timeseries.csv")
    assert header == list(series.columns) == list(back.columns)
    for name, column in zip(header, text):
        values = series.columns[name]
        assert back.columns[name].dtype == values.dtype, name
        np.testing.assert_array_equal(back.columns[name], values, err_msg=name)
        if values.dtype.kind == "f":
            parsed = np.array([float(x) for x in column])
            assert np.array_equal(parsed, values, equal_nan=True), name  # bit for bit
        else:
            assert list(column) == [str(int(v)) if values.dtype.kind in "bi" else v
                                    for v in values], name
    assert back.info == json.loads(json.dumps(series.info))
    for name, array in series.arrays.items():
        np.testing.assert_array_equal(back.arrays[name], array, err_msg=name)


def _doc_tables():
    """(the column names of docs/timeseries.md's CSV table as regular expressions, the
    array names of its run_data.npz table)."""
    text = (ROOT / "docs" / "timeseries.md").read_text()
    columns, arrays = text.split("## run_data.npz")
    names = re.findall(r"^\| `([^`]+)` \|", columns, flags=re.MULTILINE)
    patterns = [re.compile(re.escape(n).replace("<id>", r"\d+").replace("<part>", r"\w+")
                           .replace("<i>", "[1-6]").replace("<F>", "(TC|DC|WC)") + "$")
                for n in names]
    cells = re.findall(r"^\| ([^|]+) \|", arrays, flags=re.MULTILINE)
    return patterns, {name for cell in cells for name in re.findall(r"`([^`]+)`", cell)}


def test_docs_document_every_column_and_array(ideal, drake):
    patterns, arrays = _doc_tables()
    columns = set(ideal[1].columns) | set(drake[1].columns)
    undocumented = [c for c in columns if not any(p.match(c) for p in patterns)]
    assert not undocumented
    unused = [p.pattern for p in patterns if not any(p.match(c) for c in columns)]
    assert unused == [r"visible_fraction_M\d+$"]  # rendered runs with the label image
    written = set(ideal[1].arrays) | set(drake[1].arrays) | {"info_json"}
    assert written <= arrays  # the images: rendered runs (test_report's rendered run)
    assert arrays - written == {"image_first", "image_last", "image_desired"}


def test_folders_without_a_time_series_are_refused(tmp_path, ideal):
    with pytest.raises(SeriesError, match="not a folder"):
        read_run_folder(tmp_path / "missing")
    with pytest.raises(SeriesError, match="no metrics.json"):
        read_run_folder(tmp_path)
    (tmp_path / "metrics.json").write_text("{}")
    with pytest.raises(SeriesError, match="no timeseries.npz"):
        read_run_folder(tmp_path)
    write_series(ideal[1], tmp_path)
    assert read_run_folder(tmp_path).frames == ideal[1].frames
    (tmp_path / "timeseries.npz").write_bytes(b"not a zip file")
    with pytest.raises(SeriesError, match=f"{tmp_path}: cannot read its time series"):
        read_run_folder(tmp_path)
