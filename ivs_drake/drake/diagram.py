"""The eye-in-hand servoing diagram (issue: the Drake diagram).

    q ──> MultibodyPositionToGeometryPose ──> SceneGraph ──> RgbdSensor ──> FeatureExtractor
    ^                                                                              │
    │                      IdealCamera (ground truth; features in ideal mode) <── q │
    │                                                                              v
    Integrator <── ZeroOrderHold(T) <── IbvsController <── TrajectorySource <── features

The arm is kinematic by default (the paper's ideal velocity-controlled robot): the joint
velocities commanded at each video period T are held (zero-order hold) and integrated
exactly; the plant is finalized but not in the diagram, and the systems that need
kinematics keep their own plant context. With scenario.robot.arm_model "dynamic" the arm
is a real velocity-controlled arm (:func:`add_arm_drive`): a discrete MultibodyPlant in the
diagram, gravity on, whose joint controller (Drake's InverseDynamicsController on a control
plant of the arm alone) tracks the integrated command [q_d; qdot_d] with the UR5e's torque
limits (the plant clamps the actuation at the URDF's effort limits):

    qdot_d ─> Integrator ─> [q_d; qdot_d] ─> InverseDynamicsController ─> tau ─> plant
                                                     ^ [q; v] measured  <────────┘
                                                                   q ─> camera, controller

The arm's measured q feeds the camera, the IdealCamera and the controller. In "ideal" mode
the IdealCamera's features replace rendering plus extraction (no renderer is added).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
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
    """The arm and the target on a finalized plant registered with a SceneGraph.

    control_plant: with the dynamic arm, the joint controller's model (the arm alone, base
    welded at the same pose, finalized; gravity on unless robot.gravity_compensation is
    off); None with the kinematic arm.
    """

    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: object
    frame_C: object
    X_WT: np.ndarray
    target: dict
    control_plant: MultibodyPlant | None = None


def make_station(builder: DiagramBuilder, scenario: Scenario) -> Station:
    """Add a SceneGraph to ``builder`` and build the plant with the arm and the target.

    Kinematic arm: the plant is finalized but not added to the diagram. Dynamic arm: a
    discrete plant of robot.plant_time_step_s in the diagram, gravity on (Drake's default,
    -9.81 m/s^2 along W's z), its six actuators limited to the URDF's effort limits, and
    the joint controller's own plant of the arm (:attr:`Station.control_plant`).
    """
    robot = scenario.robot
    if robot is None:
        raise ValueError(f"scenario {scenario.name!r} has no robot section (needed by Drake)")
    X_WBase = RigidTransform(robot.X_WBase.X())
    control_plant = None
    if robot.arm_model == "dynamic":
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, robot.plant_time_step_s)
        # Live output ports: the plant's step is then a discrete update, made at a video
        # frame together with the command's hold, so the frame's command is computed from
        # the arm's state at the frame (sampled ports step the plant first, as an
        # unrestricted update, and the controller would see the state one step later).
        plant.SetUseSampledOutputPorts(False)
        control_plant = MultibodyPlant(time_step=0.0)
        add_arm(control_plant, X_WBase)
        if not robot.gravity_compensation:  # a controller that does not know gravity
            control_plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        control_plant.Finalize()
    else:
        scene_graph = builder.AddSystem(SceneGraph())
        plant = MultibodyPlant(time_step=0.0)
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    arm = add_arm(plant, X_WBase)
    X_WT = robot.X_WT.X()
    target = add_target(plant, scenario, X_WT)
    plant.Finalize()
    return Station(plant, scene_graph, arm, camera_frame(plant, arm), X_WT, target,
                   control_plant)


@dataclass
class ArmDrive:
    """How the held joint-velocity command moves the arm (:func:`add_arm_drive`).

    integrator: the command's integral q_d (its state is the commanded position).
    q: output port of the arm's joint positions (the plant's measured ones when dynamic).
    controller: the InverseDynamicsController (None when kinematic); tau: output port of
    the joint torques the plant applies (N m, after the effort limits; None when
    kinematic).
    """

    integrator: Integrator
    q: object
    controller: InverseDynamicsController | None = None
    tau: object | None = None


def add_arm_drive(builder, station: Station, qdot_command, robot) -> ArmDrive:
    """Drive the arm with the held joint velocities ``qdot_command`` (an output port).

    Kinematic: q = the integral of the command, posed into the SceneGraph. Dynamic: the
    integral q_d and the command qdot_d are the desired state of Drake's
    InverseDynamicsController (kp robot.joint_kp_per_s2, kd robot.joint_kd_per_s, no
    integral term, no reference acceleration) on the station's control plant:
    tau = M(q) (kp (q_d - q) + kd (qdot_d - v)) + C(q, v) v - tau_g(q), applied to the
    plant's arm actuators, which clamp it at their effort limits (150 N m base, shoulder,
    elbow; 28 N m wrists: models/ur5e.urdf); q is the plant's measured position. The
    controller is evaluated at every plant step (robot.plant_time_step_s), as a real
    arm's joint servo runs faster than its velocity command.
    """
    plant, n_q = station.plant, station.plant.num_positions()
    integrator = builder.AddSystem(Integrator(n_q))
    builder.Connect(qdot_command, integrator.get_input_port())
    if plant.time_step() == 0.0:  # kinematic
        to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
        builder.Connect(integrator.get_output_port(), to_pose.get_input_port())
        builder.Connect(to_pose.get_output_port(),
                        station.scene_graph.get_source_pose_port(plant.get_source_id()))
        return ArmDrive(integrator, integrator.get_output_port())
    controller = builder.AddSystem(InverseDynamicsController(
        station.control_plant, kp=np.full(n_q, robot.joint_kp_per_s2), ki=np.zeros(n_q),
        kd=np.full(n_q, robot.joint_kd_per_s), has_reference_acceleration=False))
    controller.set_name("joint_controller")
    desired = builder.AddSystem(Multiplexer([n_q, n_q]))
    builder.Connect(integrator.get_output_port(), desired.get_input_port(0))
    builder.Connect(qdot_command, desired.get_input_port(1))
    builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
    builder.Connect(plant.get_state_output_port(station.arm),
                    controller.get_input_port_estimated_state())
    builder.Connect(controller.get_output_port_control(),
                    plant.get_actuation_input_port(station.arm))
    measured = builder.AddSystem(Demultiplexer([n_q, n_q]))
    builder.Connect(plant.get_state_output_port(station.arm), measured.get_input_port())
    return ArmDrive(integrator, measured.get_output_port(0), controller,
                    plant.get_net_actuation_output_port(station.arm))


def set_arm_positions(station: Station, drive: ArmDrive, root_context, q) -> None:
    """Start the arm at the joint positions q (6,), at rest, and its command there."""
    drive.integrator.set_integral_value(
        drive.integrator.GetMyMutableContextFromRoot(root_context), q)
    plant = station.plant
    if plant.time_step() > 0.0:  # dynamic: the plant has its own state
        plant_context = plant.GetMyMutableContextFromRoot(root_context)
        plant.SetPositions(plant_context, station.arm, q)
        plant.SetVelocities(plant_context, station.arm, np.zeros(plant.num_velocities()))


@dataclass
class ServoDiagram:
    """The built diagram and handles on its systems (sensor and extractor None in ideal)."""

    diagram: object
    station: Station
    drive: ArmDrive
    ideal_camera: IdealCamera
    sensor: object
    extractor: FeatureExtractor | None
    source: TrajectorySource
    controller: IbvsController
    visualizer: MeshcatVisualizer | None

    @property
    def integrator(self) -> Integrator:
        """The joint-velocity command's integrator (the commanded positions)."""
        return self.drive.integrator

    def set_initial_positions(self, root_context, q) -> None:
        """Start the arm (and its command) at the joint positions q."""
        set_arm_positions(self.station, self.drive, root_context, q)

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
    drive = add_arm_drive(builder, station, hold.get_output_port(), scenario.robot)
    q_port = drive.q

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
    if drive.tau is not None:
        builder.ExportOutput(drive.tau, "tau")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    return ServoDiagram(builder.Build(), station, drive, ideal, sensor, extractor, source,
                        ibvs, visualizer)
