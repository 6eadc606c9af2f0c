"""The rendered target (ivs_drake.drake.target, .camera) and the FeatureExtractor on real renders.

Ground truth: the label image (each mark's own RenderLabel), pinhole projections of the
scenario's mark centres, and 3D ray casting (core.raycast) for which mark is hidden.
Scenario ``paper``, target frame T = world W, a camera fixed at the scenario's poses.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ivs_drake.core.camera import Intrinsics
from ivs_drake.core.features import extract_blobs, to_gray
from ivs_drake.core.pose import look_at
from ivs_drake.core.raycast import Plate, hidden_marks
from ivs_drake.drake.arm import add_arm, camera_frame
from ivs_drake.drake.camera import add_camera, camera_info, render_images, render_scene
from ivs_drake.drake.systems.feature_extractor import FeatureExtractor
from ivs_drake.drake.target import add_target
from ivs_drake.scenario import load_scenario

LABEL_BASE = 100
EMPTY_LABEL = 32766  # RenderLabel.kEmpty
THRESHOLD = 128


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper")


def occluding_pose(scenario) -> np.ndarray:
    """X_TC of a camera 0.6 m beyond a point of P1's plate, on the line from mark 7 (index 6)
    through that point, looking at the marks' centroid: P1 hides mark 7."""
    p_TM = scenario.p_TM()
    p_TQ = 0.6 * scenario.plates()[0][0][3]  # inside P1's plate, between camera and mark 7
    direction = (p_TQ - p_TM[6]) / np.linalg.norm(p_TQ - p_TM[6])
    return look_at(p_TQ + 0.6 * direction, p_TM.mean(axis=0))


def label_centroids(label: np.ndarray, n: int) -> np.ndarray:
    """(n, 2) centroid of each mark's label pixels (+0.5 convention); NaN when absent."""
    uv = np.full((n, 2), np.nan)
    for k in range(n):
        rows, cols = np.nonzero(label == LABEL_BASE + k)
        if rows.size:
            uv[k] = cols.mean() + 0.5, rows.mean() + 0.5
    return uv


def interior(mask: np.ndarray) -> np.ndarray:
    """The pixels of mask whose 4 neighbours are in mask too (no anti-aliased edge)."""
    inner = mask.copy()
    inner[1:-1, 1:-1] &= mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    inner[[0, -1], :] = inner[:, [0, -1]] = False
    return inner


@pytest.fixture(scope="module", params=["vtk", "gl"])
def engine(request):
    """Each render engine (truth.renderer); gl needs an X display (conftest x_display)."""
    if request.param == "gl":
        request.getfixturevalue("x_display")
    return request.param


@pytest.fixture(scope="module")
def renders(scenario, engine):
    poses = {"desired": scenario.X_TD(), "initial": scenario.X_TC_initial()}
    return {name: (X_TC, *render_scene(scenario, np.eye(4), X_WC=X_TC, engine=engine))
            for name, X_TC in poses.items()}


@pytest.mark.parametrize("pose", ["desired", "initial"])
def test_centroids_match_labels_and_projections(scenario, renders, pose):
    X_TC, rgba, label = renders[pose]
    n = len(scenario.mark_ids())
    assert set(np.unique(label)) == {EMPTY_LABEL, LABEL_BASE - 1} | set(
        range(LABEL_BASE, LABEL_BASE + n))
    label_uv = label_centroids(label, n)
    blobs = extract_blobs(rgba, threshold=THRESHOLD, min_area_px=4, max_area_px=5000)
    assert len(blobs) == n
    nearest = np.linalg.norm(blobs.uv[None] - label_uv[:, None], axis=2).argmin(axis=1)
    colour_minus_label = np.linalg.norm(blobs.uv[nearest] - label_uv, axis=1)
    label_minus_projection = np.linalg.norm(label_uv - scenario.project_marks(X_TC), axis=1)
    print(f"\n{pose}: |colour - label| max {colour_minus_label.max():.3f} px; "
          f"|label - projection| max {label_minus_projection.max():.3f}, mean "
          f"{label_minus_projection.mean():.3f} px")
    assert colour_minus_label.max() < 0.5
    assert label_minus_projection.max() < 0.5


@pytest.mark.parametrize("pose", ["desired", "initial"])
def test_grey_levels(scenario, renders, pose):
    _, rgba, label = renders[pose]
    n = len(scenario.mark_ids())
    gray = to_gray(rgba)
    marks = interior((label >= LABEL_BASE) & (label < LABEL_BASE + n))
    plates = interior(label == LABEL_BASE - 1)
    background = interior(label == EMPTY_LABEL)
    print(f"\n{pose}: marks grey >= {gray[marks].min()} (median {np.median(gray[marks])}), "
          f"plates <= {gray[plates].max()} (median {np.median(gray[plates])}), "
          f"background <= {gray[background].max()}")
    assert gray[marks].min() >= 200
    assert gray[plates].max() <= 60
    assert gray[background].max() <= 60


def make_camera_diagram(scenario, X_WC, initial_uv):
    """Target (T = W), a camera fixed at X_WC, its colour image into a FeatureExtractor."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_target(plant, scenario, np.eye(4), LABEL_BASE)
    plant.Finalize()
    sensor = add_camera(builder, scene_graph, None, scene_graph.world_frame_id(),
                        scenario.camera.intrinsics(), X_PC=X_WC)
    extractor = builder.AddSystem(FeatureExtractor(
        initial_uv, period_s=scenario.camera.period_s, threshold=THRESHOLD, gate_px=15.0))
    builder.Connect(sensor.color_image_output_port(), extractor.color_image_input_port())
    return builder.Build(), sensor, extractor


def test_hidden_mark_is_reported_missing(scenario):
    X_TC = occluding_pose(scenario)
    plates = [Plate(name, v, n) for name, (v, n) in zip(scenario.part_names(), scenario.plates())]
    hidden, hidden_by = hidden_marks(X_TC[:3, 3], scenario.p_TM(), scenario.mark_part_index(),
                                     plates)
    assert np.flatnonzero(hidden).tolist() == [6] and hidden_by[6] == 0  # ground truth

    # The operator's initial correspondence: projected centres, including the hidden one.
    diagram, sensor, extractor = make_camera_diagram(scenario, X_TC,
                                                     scenario.project_marks(X_TC))
    simulator = Simulator(diagram)
    simulator.Initialize()  # processes the first frame
    context = extractor.GetMyContextFromRoot(simulator.get_context())
    features = extractor.features_output_port().Eval(context).reshape(-1, 2)
    found = extractor.found_output_port().Eval(context)
    _, label = render_images(sensor, simulator.get_context())
    label_uv = label_centroids(label, len(found))

    assert found.tolist() == [0.0 if k == 6 else 1.0 for k in range(len(found))]
    assert np.all(np.isnan(features[6])) and not np.any(label == LABEL_BASE + 6)
    visible = np.flatnonzero(found)
    error = np.linalg.norm(features[visible] - label_uv[visible], axis=1)
    print(f"\noccluded view: mark 7 missing; |features - label| max {error.max():.3f} px")
    assert error.max() < 0.5

    # One frame per period, held in between.
    simulator.AdvanceTo(3 * scenario.camera.period_s + 1e-6)
    assert extractor.extractor_state(context).time_s == pytest.approx(
        3 * scenario.camera.period_s)
    np.testing.assert_allclose(extractor.features_output_port().Eval(context).reshape(-1, 2),
                               features, atol=1e-9)  # a still camera: the same features


def test_render_time_per_frame(scenario):
    diagram, sensor, _ = make_camera_diagram(scenario, scenario.X_TD(), scenario.desired_image())
    context = diagram.CreateDefaultContext()
    render_images(sensor, context)  # warm up
    times = []
    for k in range(5):
        context.SetTime(0.04 * (k + 1))  # invalidates the cached images
        start = time.perf_counter()
        render_images(sensor, context)
        times.append(time.perf_counter() - start)
    print(f"\ncolour + label 640x480: median {1e3 * np.median(times):.1f} ms per frame")
    assert np.median(times) < 1.0  # generous: CPU rendering under load


def test_arm_camera_renders_like_a_fixed_camera(scenario):
    """render_scene at an arm configuration q equals a fixed camera at camera_link's pose."""
    q = np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.4])
    plant = MultibodyPlant(time_step=0.0)
    arm = add_arm(plant)
    plant.Finalize()
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, arm, q)
    X_WC = camera_frame(plant, arm).CalcPoseInWorld(plant_context).GetAsMatrix4()
    X_WT = X_WC @ np.linalg.inv(scenario.X_TD())  # the camera at q is at the desired pose
    _, label_arm = render_scene(scenario, X_WT, q=q)
    _, label_fixed = render_scene(scenario, X_WT, X_WC=X_WC)
    n = len(scenario.mark_ids())
    marks_arm, marks_fixed = label_centroids(label_arm, n), label_centroids(label_fixed, n)
    np.testing.assert_allclose(marks_arm, marks_fixed, atol=1e-6)
    np.testing.assert_allclose(marks_arm, scenario.desired_image(), atol=0.5)


def test_unknown_or_unusable_renderer_is_refused(scenario, monkeypatch):
    """truth.renderer must be vtk or gl; gl without an X display is a ValueError naming
    DISPLAY, from check_renderer, add_renderer, run_drake and preview_task (before any
    set-up). (A DISPLAY naming no server: tests/app/test_cli.py, in a process of its own,
    since Drake keeps the first display it opened.)"""
    from pydrake.geometry import SceneGraph

    from ivs_drake.drake.camera import add_renderer, check_renderer
    from ivs_drake.drake.preview import preview_task
    from ivs_drake.drake.run import run_drake
    from ivs_drake.scenario import with_overrides

    with pytest.raises(ValueError, match="renderer must be one of 'vtk', 'gl'"):
        check_renderer("opengl")
    with pytest.raises(ValueError, match="truth.renderer"):
        with_overrides(scenario, **{"truth.renderer": "opengl"})
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(ValueError, match="needs an X display and DISPLAY is not set"):
        add_renderer(SceneGraph(), engine="gl")
    gl = with_overrides(scenario, **{"truth.renderer": "gl"})
    with pytest.raises(ValueError, match="DISPLAY is not set"):
        run_drake(gl, mode="rendered")
    with pytest.raises(ValueError, match="DISPLAY is not set"):  # not "no mark found"
        preview_task(gl)
    assert run_drake(gl, mode="ideal").status == "converged"  # an ideal run renders nothing


def test_bad_arguments(scenario):
    with pytest.raises(ValueError, match="skew"):
        camera_info(Intrinsics(800.0, 800.0, 320.0, 240.0, 640, 480, skew=1.0))
    info = camera_info(scenario.camera.intrinsics())
    assert (info.center_x(), info.center_y(), info.focal_x()) == (320.0, 240.0, 800.0)
    with pytest.raises(ValueError, match="exactly one"):
        render_scene(scenario, np.eye(4))
    plant = MultibodyPlant(time_step=0.0)
    with pytest.raises(ValueError, match="SceneGraph source"):
        add_target(plant, scenario, np.eye(4))
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    with pytest.raises(ValueError, match="X_WT"):
        add_target(plant, scenario, np.ones((4, 4)))
    with pytest.raises(ValueError, match="plate_label"):
        add_target(plant, scenario, np.eye(4), plate_label=LABEL_BASE + 3)
    with pytest.raises(ValueError, match="mark_label_base"):
        add_target(plant, scenario, np.eye(4), mark_label_base=32760)
