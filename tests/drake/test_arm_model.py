"""The UR5e model (models/ur5e.urdf) against the published DH kinematics, and one rendering.

Ground truth: an independent standard-DH forward kinematics written here in numpy, the limits
read from the URDF with an XML parser, and pinhole projections of known disk centres.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    Cylinder,
    DepthRange,
    DepthRenderCamera,
    GeometryInstance,
    LightParameter,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    RenderLabel,
    Rgba,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from ivs_drake.core.features import extract_blobs
from ivs_drake.drake.arm import UR5E_JOINTS, UR5E_URDF, add_arm, camera_frame, tool_frame

# Published UR5e standard DH parameters (Universal Robots).
DH_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
DH_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
DH_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
CAMERA_OFFSET_M = 0.05  # camera_link along tool0's +z (models/ur5e.urdf)


def dh_forward_kinematics(q) -> np.ndarray:
    """4x4 pose of DH frame 6 (tool0) in DH frame 0 (base_link): prod Rz Tz Tx Rx."""
    T = np.eye(4)
    for theta, d, a, alpha in zip(q, DH_D, DH_A, DH_ALPHA):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


def make_arm_plant(X_WBase=None):
    plant = MultibodyPlant(time_step=0.0)
    arm = add_arm(plant, X_WBase)
    plant.Finalize()
    return plant, arm


def test_tool0_at_zero_configuration():
    plant, arm = make_arm_plant()
    context = plant.CreateDefaultContext()
    p_WT = tool_frame(plant, arm).CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(p_WT, [-0.817, -0.233, 0.063], atol=1e-3)
    np.testing.assert_allclose(p_WT, dh_forward_kinematics(np.zeros(6))[:3, 3], atol=1e-12)


def test_forward_kinematics_matches_standard_dh():
    X_WBase = RigidTransform(RollPitchYaw(0.1, -0.2, 0.7), [0.3, -0.1, 0.8])
    plant, arm = make_arm_plant(X_WBase)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(0)
    T_BaseC = np.eye(4)
    T_BaseC[2, 3] = CAMERA_OFFSET_M
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 6)
        plant.SetPositions(context, arm, q)
        expected = X_WBase.GetAsMatrix4() @ dh_forward_kinematics(q)
        got = tool_frame(plant, arm).CalcPoseInWorld(context).GetAsMatrix4()
        got_camera = camera_frame(plant, arm).CalcPoseInWorld(context).GetAsMatrix4()
        worst = max(worst, np.abs(got - expected).max())
        np.testing.assert_allclose(got, expected, atol=1e-9)
        np.testing.assert_allclose(got_camera, expected @ T_BaseC, atol=1e-9)
    print(f"\nFK vs DH, 50 configurations: max |difference| {worst:.2e}")
    # The base pose as a (4, 4) array places the arm the same; a non-rigid one is named.
    array_plant, array_arm = make_arm_plant(X_WBase.GetAsMatrix4())
    array_context = array_plant.CreateDefaultContext()
    array_plant.SetPositions(array_context, array_arm, q)
    np.testing.assert_allclose(
        tool_frame(array_plant, array_arm).CalcPoseInWorld(array_context).GetAsMatrix4(),
        expected, atol=1e-12)
    with pytest.raises(ValueError, match="X_WBase is not a rigid transform"):
        make_arm_plant(2.0 * np.eye(4))


def urdf_limits():
    root = ET.parse(UR5E_URDF).getroot()
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") == "revolute":
            limits[joint.get("name")] = {k: float(v) for k, v in limit.attrib.items()}
    return limits


def test_limits_and_actuators_match_the_urdf():
    plant, arm = make_arm_plant()
    limits = urdf_limits()
    assert tuple(limits) == UR5E_JOINTS
    assert plant.num_positions() == 6 and plant.num_actuators() == 6
    for name, limit in limits.items():
        joint = plant.GetJointByName(name, arm)
        assert joint.position_lower_limits()[0] == pytest.approx(limit["lower"])
        assert joint.position_upper_limits()[0] == pytest.approx(limit["upper"])
        assert joint.velocity_upper_limits()[0] == pytest.approx(limit["velocity"])
        assert joint.velocity_lower_limits()[0] == pytest.approx(-limit["velocity"])
    np.testing.assert_allclose(plant.GetVelocityUpperLimits(), np.pi)  # 180 deg/s, published
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), [2 * np.pi] * 2 + [np.pi]
                               + [2 * np.pi] * 3)
    actuated = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    assert tuple(actuated) == UR5E_JOINTS
    np.testing.assert_allclose(plant.GetEffortUpperLimits(), [150, 150, 150, 28, 28, 28])
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(21.8)


# The rendering check ---------------------------------------------------------------------------
WIDTH, HEIGHT, FOCAL_PX = 320, 240, 300.0
DISK_RADIUS_M, DISK_THICKNESS_M = 0.012, 2e-4
P_C_DISKS = np.array(  # disk centres in the camera frame C, m
    [[0.0, 0.0, 0.4], [0.043, -0.031, 0.4], [-0.1, 0.07, 0.4], [0.12, 0.06, 0.45],
     [-0.09, -0.075, 0.38]]
)
FIRST_LABEL = 100


def test_rendered_disk_centroids_match_pinhole_projection():
    """Drake (cx = W/2, cy = H/2): centroid in (index + 0.5) pixels equals K X / Z."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    arm = add_arm(plant)
    plant.Finalize()
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(
        default_clear_color=[0.05, 0.05, 0.05],
        lights=[LightParameter(type="directional", frame="camera", direction=[0, 0, 1])],
    )))
    q = np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.4])
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, arm, q)
    frame_C = camera_frame(plant, arm)
    X_WC = frame_C.CalcPoseInWorld(plant_context)

    # Thin white disks facing the camera (cylinder axis = C's z), front face centre at p_C.
    source = scene_graph.RegisterSource("marks")
    for k, p_C in enumerate(P_C_DISKS):
        X_WD = X_WC @ RigidTransform(p_C + [0.0, 0.0, DISK_THICKNESS_M / 2])
        geometry = scene_graph.RegisterAnchoredGeometry(
            source, GeometryInstance(X_WD, Cylinder(DISK_RADIUS_M, DISK_THICKNESS_M), f"m{k}"))
        properties = PerceptionProperties()
        properties.AddProperty("phong", "diffuse", Rgba(1.0, 1.0, 1.0, 1.0))
        properties.AddProperty("label", "id", RenderLabel(FIRST_LABEL + k))
        scene_graph.AssignRole(source, geometry, properties)

    core = RenderCameraCore(
        "vtk", CameraInfo(WIDTH, HEIGHT, FOCAL_PX, FOCAL_PX, WIDTH / 2, HEIGHT / 2),
        ClippingRange(0.01, 10.0), RigidTransform())
    sensor = builder.AddSystem(RgbdSensor(
        plant.GetBodyFrameIdOrThrow(frame_C.body().index()), frame_C.GetFixedPoseInBodyFrame(),
        ColorRenderCamera(core, False), DepthRenderCamera(core, DepthRange(0.02, 9.0))))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyContextFromRoot(context), arm, q)
    sensor_context = sensor.GetMyContextFromRoot(context)
    rgba = sensor.color_image_output_port().Eval(sensor_context).data
    label = sensor.label_image_output_port().Eval(sensor_context).data[:, :, 0]

    K = np.array([[FOCAL_PX, 0.0, WIDTH / 2], [0.0, FOCAL_PX, HEIGHT / 2], [0.0, 0.0, 1.0]])
    projected = (P_C_DISKS @ K.T)[:, :2] / P_C_DISKS[:, 2:]
    # Nothing of the arm (labels = body indices) is in view: only the disks and the background.
    assert set(np.unique(label)) == {int(RenderLabel.kEmpty)} | set(
        range(FIRST_LABEL, FIRST_LABEL + len(P_C_DISKS)))
    label_uv = np.array([
        [cols.mean() + 0.5, rows.mean() + 0.5]
        for rows, cols in (np.nonzero(label == FIRST_LABEL + k) for k in range(len(P_C_DISKS)))
    ])
    blobs = extract_blobs(rgba, threshold=128, min_area_px=20, max_area_px=5000)
    assert len(blobs) == len(P_C_DISKS)
    order = np.argmin(np.linalg.norm(blobs.uv[None] - projected[:, None], axis=2), axis=1)
    colour_offset = blobs.uv[order] - projected
    label_offset = label_uv - projected
    print(f"\nrendered - projected (px), colour: max {np.abs(colour_offset).max():.3f}, mean "
          f"{colour_offset.mean(axis=0).round(3)}; label: max {np.abs(label_offset).max():.3f}, "
          f"mean {label_offset.mean(axis=0).round(3)}")
    # The alternative convention (centroid at the pixel index) would be off by 0.5 px.
    assert np.abs(colour_offset).max() < 0.3
    assert np.abs(colour_offset.mean(axis=0)).max() < 0.1
    assert np.abs(label_offset).max() < 0.3
    # The marks are white, the background dark (default_clear_color set).
    assert np.median(rgba[label == int(RenderLabel.kEmpty), :3]) < 30
