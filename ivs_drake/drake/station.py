"""The station of a servo diagram: the arm, the target and the workcell on one plant
registered with a SceneGraph (:func:`make_station`), and how the held joint-velocity
command moves the arm (:func:`add_arm_drive`: kinematic, or a dynamic plant under Drake's
InverseDynamicsController). :mod:`.diagram` wires them to the cameras and the controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Integrator, Multiplexer
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ..scenario import Scenario
from .arm import add_arm, camera_frame
from .target import add_target
from .workcell import add_workcell


@dataclass
class Station:
    """The arm, the target and the workcell on a finalized plant registered with a
    SceneGraph.

    workcell: the workcell's proximity GeometryIds by name (:func:`.workcell.add_workcell`).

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
    workcell: dict = field(default_factory=dict)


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
        # frame after the command's hold (the controller's unrestricted update), so the
        # frame's command is computed from the arm's state at the frame (sampled ports
        # step the plant as an unrestricted update too: the controller would read the
        # sampled state of the step before).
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
    workcell = add_workcell(plant, scenario.workcell)
    plant.Finalize()
    return Station(plant, scene_graph, arm, camera_frame(plant, arm), X_WT, target,
                   control_plant, workcell)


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
