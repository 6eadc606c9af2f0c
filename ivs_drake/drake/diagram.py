"""The eye-in-hand servoing diagram (issue: the Drake diagram).

    q ──> MultibodyPositionToGeometryPose ──> SceneGraph ──> RgbdSensor ──> FeatureExtractor
    ^                                                                              │
    │                      IdealCamera (ground truth; features in ideal mode) <── q │
    │                                                                              v
    Integrator <── ZeroOrderHold(T) <── IbvsController <── TrajectorySource <── features

The arm is kinematic by default (the paper's ideal velocity-controlled robot): the joint
velocities commanded at each video period T are held (zero-order hold) and integrated
exactly; the plant is finalized but not in the diagram, and the systems that need
kinematics keep their own plant context. With scenario.robot.arm_model "dynamic", a
discrete plant in the diagram follows the integrated command with PD-controlled actuators
(:func:`_add_arm_drive`); the arm's measured q feeds the camera and the controller. In "ideal" mode the IdealCamera's features replace rendering plus
extraction (no renderer is added).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    Integrator,
    Multiplexer,
    ZeroOrderHold,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ..choices import MODES
from ..scenario import Scenario
from .arm import add_arm, camera_frame
from .camera import add_camera
from .feature_extractor import FeatureExtractor
from .ibvs_controller import IbvsController
from .ideal_camera import IdealCamera
from .target import add_target
from .trajectory_source import TrajectorySource


@dataclass
class Station:
    """The arm and the target on a finalized plant registered with a SceneGraph."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: object
    frame_C: object
    X_WT: np.ndarray
    target: dict


def make_station(builder: DiagramBuilder, scenario: Scenario) -> Station:
    """Add a SceneGraph to ``builder`` and build the plant with the arm and the target.

    Kinematic arm: the plant is finalized but not added to the diagram. Dynamic arm: a
    discrete plant in the diagram, gravity off, PD-controlled actuators.
    """
    robot = scenario.robot
    if robot is None:
        raise ValueError(f"scenario {scenario.name!r} has no robot section (needed by Drake)")
    if robot.arm_model == "dynamic":
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, robot.plant_time_step_s)
    else:
        scene_graph = builder.AddSystem(SceneGraph())
        plant = MultibodyPlant(time_step=0.0)
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    arm = add_arm(plant, RigidTransform(robot.X_WBase.X()))
    X_WT = robot.X_WT.X()
    target = add_target(plant, scenario, X_WT)
    if robot.arm_model == "dynamic":
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        for i in range(plant.num_actuators()):  # the arm's six (indices exist before Finalize)
            plant.get_mutable_joint_actuator(JointActuatorIndex(i)).set_controller_gains(
                PdControllerGains(p=robot.pd_stiffness_Nm_per_rad,
                                  d=robot.pd_damping_Nms_per_rad))
    plant.Finalize()
    return Station(plant, scene_graph, arm, camera_frame(plant, arm), X_WT, target)


def _add_arm_drive(builder, station: Station, qdot_command):
    """Drive the arm with the held joint velocities; returns (integrator, q output port).

    Kinematic: q = the integral of the command, posed into the SceneGraph. Dynamic: the
    integral is the PD actuators' desired position, the command their desired velocity,
    and q is the plant's measured position.
    """
    plant, n_q = station.plant, station.plant.num_positions()
    integrator = builder.AddSystem(Integrator(n_q))
    builder.Connect(qdot_command, integrator.get_input_port())
    if plant.time_step() == 0.0:  # kinematic
        to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
        builder.Connect(integrator.get_output_port(), to_pose.get_input_port())
        builder.Connect(to_pose.get_output_port(),
                        station.scene_graph.get_source_pose_port(plant.get_source_id()))
        return integrator, integrator.get_output_port()
    desired = builder.AddSystem(Multiplexer([n_q, n_q]))
    builder.Connect(integrator.get_output_port(), desired.get_input_port(0))
    builder.Connect(qdot_command, desired.get_input_port(1))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(station.arm))
    measured = builder.AddSystem(Demultiplexer([n_q, n_q]))
    builder.Connect(plant.get_state_output_port(station.arm), measured.get_input_port())
    return integrator, measured.get_output_port(0)


@dataclass
class ServoDiagram:
    """The built diagram and handles on its systems (sensor and extractor None in ideal)."""

    diagram: object
    station: Station
    integrator: Integrator
    ideal_camera: IdealCamera
    sensor: object
    extractor: FeatureExtractor | None
    source: TrajectorySource
    controller: IbvsController
    visualizer: MeshcatVisualizer | None

    def set_initial_positions(self, root_context, q) -> None:
        """Start the arm (and its command) at the joint positions q."""
        self.integrator.set_integral_value(
            self.integrator.GetMyMutableContextFromRoot(root_context), q)
        plant = self.station.plant
        if plant.time_step() > 0.0:  # dynamic: the plant has its own state
            plant.SetPositions(plant.GetMyMutableContextFromRoot(root_context),
                               self.station.arm, q)

    def q(self, root_context):
        """The arm's joint positions (the plant's measured ones with a dynamic arm)."""
        return self.diagram.GetOutputPort("q").Eval(root_context)

    def features_system(self):
        """The system whose ``features`` and ``found`` ports the controller uses."""
        return self.extractor if self.extractor is not None else self.ideal_camera


def make_servo_diagram(scenario: Scenario, *, mode: str, controller: str, s_star, Z_star,
                       initial_uv, potentials: str | None = None, planner: str | None = None,
                       accept=None, meshcat: Meshcat | None = None) -> ServoDiagram:
    """Build the servoing diagram.

    Args:
        scenario: the task (scenario.robot places the arm and the target).
        mode: "rendered" (RgbdSensor + FeatureExtractor) or "ideal" (IdealCamera).
        controller: "planned" or a classic IBVS law (see IbvsController).
        s_star: (n, 2) desired image, taught by showing; Z_star (n,) its true depths
            (used by the classic laws only).
        initial_uv: (n, 2) where the marks are in the first image (the operator's
            correspondence for the tracker; rendered mode).
        potentials: the planner's repulsive potentials (None: the scenario's).
        planner: the planner's stages (None: the scenario's planner.method); accept: an
            optional test of a planned path (the run's joint-path check).
        meshcat: if given, a MeshcatVisualizer draws the scene (illustration role).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    builder = DiagramBuilder()
    station = make_station(builder, scenario)
    plant, scene_graph = station.plant, station.scene_graph
    n_q = plant.num_positions()
    period_s = scenario.camera.period_s

    hold = builder.AddSystem(ZeroOrderHold(period_s, n_q))
    integrator, q_port = _add_arm_drive(builder, station, hold.get_output_port())

    ideal = builder.AddSystem(IdealCamera(scenario, plant, station.frame_C, station.X_WT))
    builder.Connect(q_port, ideal.GetInputPort("q"))
    sensor = extractor = None
    features = ideal
    if mode == "rendered":
        sensor = add_camera(builder, scene_graph, plant, station.frame_C,  # the true camera
                            scenario.true_intrinsics(), X_PC=scenario.X_CC_true())
        vision = scenario.vision
        extractor = builder.AddSystem(FeatureExtractor(
            initial_uv, period_s=period_s, threshold=vision.threshold_gray,
            min_area_px=vision.min_area_px, max_area_px=vision.max_area_px,
            gate_px=vision.gate_px, noise_px=scenario.noise_px, noise_seed=scenario.noise_seed))
        builder.Connect(sensor.color_image_output_port(), extractor.color_image_input_port())
        features = extractor

    source = builder.AddSystem(TrajectorySource(scenario, s_star, controller == "planned",
                                                potentials, planner, accept))
    ibvs = builder.AddSystem(IbvsController(scenario, plant, station.frame_C, controller,
                                            s_star, Z_star))
    for name in ("features", "found"):
        port = features.GetOutputPort(name)
        builder.Connect(port, source.GetInputPort(name))
        builder.Connect(port, ibvs.GetInputPort(name))
    for name in ("s_star", "s_star_dot", "rho_star"):
        builder.Connect(source.GetOutputPort(name), ibvs.GetInputPort(name))
    builder.Connect(ideal.GetOutputPort("depth"), ibvs.GetInputPort("depth"))
    builder.Connect(q_port, ibvs.GetInputPort("q"))
    builder.Connect(ibvs.GetOutputPort("qdot"), hold.get_input_port())
    builder.ExportOutput(q_port, "q")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    return ServoDiagram(builder.Build(), station, integrator, ideal, sensor, extractor, source,
                        ibvs, visualizer)
