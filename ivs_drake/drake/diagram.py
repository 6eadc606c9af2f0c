"""The eye-in-hand servoing diagram, built with the plan.

    q ──> MultibodyPositionToGeometryPose ──> SceneGraph ──> RgbdSensor ──> FeatureExtractor
    ^                                                     label │                  │
    │     IdealCamera (ground truth; features in ideal mode) <── q                 │
    │          │ view ──> LabelVisibility <── label (truth.label_image)            v
    Integrator <── qdot_held ── IbvsController (sampled at T) <── features, found
                                              ^
                                   ImageTrajectorySource (s*(t), ds*/dt, rho*(t))

The plan is made before the diagram exists (:mod:`ivs_drake.drake.prepare`), so the
diagram is a plain closed loop: :func:`ivs_drake.drake.run.run_drake` runs it with one
``Simulator.AdvanceTo`` whose monitor ends the run with the supervisor's status. Every
signal a notebook may want is an exported output port (:func:`make_servo_diagram`), and
the per-frame record is kept by loggers at the video rate (:class:`ServoDiagram`).

The arm is kinematic by default (the paper's ideal velocity-controlled robot): the joint
velocities commanded at each video period T are held (the controller's sampled output) and
integrated exactly; the plant is finalized but not in the diagram, and the systems that need
kinematics keep their own plant context. With scenario.robot.arm_model "dynamic" the arm
is a real velocity-controlled arm (:func:`.station.add_arm_drive`): a discrete
MultibodyPlant in the diagram, gravity on, whose joint controller (Drake's
InverseDynamicsController on a control plant of the arm alone) tracks the integrated
command [q_d; qdot_d] with the UR5e's torque limits (the plant clamps the actuation at the
URDF's effort limits):

    qdot_d ─> Integrator ─> [q_d; qdot_d] ─> InverseDynamicsController ─> tau ─> plant
                                                     ^ [q; v] measured  <────────┘
                                                                   q ─> camera, controller

The arm's measured q feeds the camera, the IdealCamera and the controller. In "ideal" mode
the IdealCamera's features replace rendering plus extraction (no renderer is added). With
either arm a ClearanceMonitor (:mod:`.systems.clearance_monitor`) reads the SceneGraph's
query port: the smallest signed distance between the arm (links, camera body) and any other
proximity geometry (the arm's unfiltered links, the target's plates), which ends the run
below robot.collision_clearance_m.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from ..core.servo_law import ServoLaw
from ..core.timing import ImageTrajectory
from ..scenario import Scenario
from ..scenario.run_config import apply_run_options
from .camera import add_camera
from .station import (
    ArmDrive,
    Station,
    add_arm_drive,
    make_station,
    set_arm_positions,
)
from .systems import (
    NO_CONTACT,
    AbstractLogger,
    ClearanceMonitor,
    FeatureExtractor,
    IbvsController,
    IdealCamera,
    ImageTrajectorySource,
    JointCommandParams,
    LabelVisibility,
)
from .task_setup import exact_camera


@dataclass
class ServoDiagram:
    """The built diagram and handles on its systems (sensor and extractor None in ideal).

    loggers: the per-frame records, by exported port name: Drake's VectorLogSink for the
    vector ports (``features``, ``found``, ``s_star``, ``s_star_dot``, ``rho_star``,
    ``T_c``, ``qdot``, ``q``, and ``visible_fraction`` with the label image),
    :class:`~.systems.abstract_logger.AbstractLogger` for ``view``, ``X_WC`` and
    ``clearance`` (the distance and the pair); all sample at the video rate from t = 0.
    """

    diagram: object
    station: Station
    drive: ArmDrive
    ideal_camera: IdealCamera
    sensor: object
    extractor: FeatureExtractor | None
    source: ImageTrajectorySource
    controller: IbvsController
    visualizer: MeshcatVisualizer | None
    loggers: dict
    _ports: dict = field(default_factory=dict, repr=False)

    @property
    def label_image(self) -> bool:
        """Whether the label image is rendered every frame (scenario.truth.label_image:
        the ``visible_fraction`` port and its logger exist)."""
        return "visible_fraction" in self.loggers

    def set_initial_positions(self, root_context, q) -> None:
        """Start the arm (and its command) at the joint positions q."""
        set_arm_positions(self.station, self.drive, root_context, q)

    def port(self, name: str, root_context):
        """The value of the diagram's exported output port ``name`` (module docstring)."""
        if name not in self._ports:  # looked up by name once
            self._ports[name] = self.diagram.GetOutputPort(name)
        return self._ports[name].Eval(root_context)

    def release(self) -> None:
        """Let the diagram be freed once the last reference to it (a Simulator, a context)
        is dropped; call it when the run is over: this handle and the diagram's systems are
        unusable after it.

        In pydrake 1.51, a diagram that holds a system written in Python is never freed
        by itself: ``DiagramBuilder.AddSystem`` ties the system, the builder and the
        diagram into a reference cycle, kept in each one's
        ``_pydrake_internal_ref_cycle_peers``, and the system's port and event callbacks
        (bound methods, held from C++) keep the Python system alive, so that the cycle is
        never collected (on Drake's issue tracker: "leaf systems implemented in python
        are immortal"). Each run then kept its plant, SceneGraph and render engine: about
        15 MB a rendered run and 3 MB an ideal one, trial after trial in a campaign's
        worker. Dropping that bookkeeping, and the attributes of this package's own
        systems (what their callbacks would still keep), frees them."""
        for system in [*self.diagram.GetSystems(), self.diagram]:
            attributes = getattr(system, "__dict__", None)
            if attributes is None:
                continue
            attributes.pop(_REF_CYCLE_PEERS, None)
            if not type(system).__module__.startswith("pydrake."):
                attributes.clear()
        for name in (f.name for f in fields(self)):
            setattr(self, name, None)

    def log(self, name: str, root_context) -> tuple[np.ndarray, object]:
        """(times (F,), values) recorded from the port ``name``: (size, F) for a vector
        port, a list of F values for an abstract one."""
        logger = self.loggers[name]
        if isinstance(logger, AbstractLogger):
            return np.asarray(logger.times_s), logger.values
        record = logger.FindLog(root_context)
        return record.sample_times(), record.data()


#: Where pydrake keeps a system's share of the reference cycles it makes (ServoDiagram.release).
_REF_CYCLE_PEERS = "_pydrake_internal_ref_cycle_peers"
#: The vector ports logged every video frame (ServoDiagram.loggers).
LOGGED_VECTORS = ("features", "found", "s_star", "s_star_dot", "rho_star", "T_c", "qdot", "q",
                  "visible_fraction")
#: The abstract ports logged every video frame, with a model value of each.
LOGGED_ABSTRACT = (("view", None), ("X_WC", RigidTransform()), ("clearance", NO_CONTACT))


def make_servo_diagram(scenario: Scenario, *, law: ServoLaw, initial_uv,
                       trajectory: ImageTrajectory | None = None,
                       meshcat: Meshcat | None = None, X_WD=None,
                       mode: str | None = None) -> ServoDiagram:
    """Build the servoing diagram with the plan (made before: :mod:`.prepare`).

    Args:
        scenario: the task (scenario.robot places the arm and the target; the camera, the
            vision and the robot's limits give the systems' parameters; scenario.run.mode:
            "rendered", RgbdSensor + FeatureExtractor, or "ideal", IdealCamera).
        law: the control law (:class:`ivs_drake.core.servo_law.ServoLaw`, its goal image s*
            taught by showing). The diagram does not prepare it: the run calls
            ``law.prepare(diagram.source.references)`` (the tracking law's models at the
            video frames) before it simulates.
        initial_uv: (n, 2) where the marks are in the first image (the operator's
            correspondence for the tracker; rendered mode).
        trajectory: the planned image trajectories (the planned law), None to hold s*.
        meshcat: if given, a MeshcatVisualizer draws the scene (illustration role).
        X_WD: (4, 4) the camera pose at the taught joints: a pbvs law then gets the arm's
            measured displacement (:class:`.ibvs_controller.IbvsController`).
        mode: overrides scenario.run.mode
            (:func:`ivs_drake.scenario.run_config.apply_run_options`).

    Exported output ports: ``q`` (6, rad), ``X_WC`` (abstract RigidTransform, the nominal
    camera frame), ``view`` (abstract View: the ground truth), ``depth`` (n, m),
    ``features`` (2n px, NaN missing), ``found`` (n), ``s_star``, ``s_star_dot`` (2n),
    ``rho_star`` (n), ``T_c`` (6, [v; w] in C), ``qdot`` (6, rad/s), ``failure``
    (abstract str), ``joint_limit`` (6), ``min_clearance`` (1, m: the smallest signed
    distance of the arm to any other proximity geometry, +inf beyond
    :data:`.systems.clearance_monitor.CLEARANCE_RANGE_M`), ``clearance`` (abstract
    :class:`.systems.clearance_monitor.Clearance`: that distance and the pair's names);
    rendered: ``color_image`` and ``label_image``
    (each renders when evaluated), and with scenario.truth.label_image
    ``visible_fraction`` (n; a LabelVisibility, which renders the label image every
    frame); dynamic arm: ``tau`` (6, N m).
    """
    scenario = apply_run_options(scenario, mode=mode)
    builder = DiagramBuilder()
    station = make_station(builder, scenario)
    robot, period_s = scenario.robot, scenario.camera.period_s
    exported = {}
    params = JointCommandParams(robot.damping, robot.sigma_threshold,
                                robot.joint_limit_margin_rad, period_s)
    ibvs = builder.AddSystem(IbvsController(law, station.plant, station.frame_C, params,
                                            X_WD=X_WD))
    drive = add_arm_drive(builder, station, ibvs.GetOutputPort("qdot_held"), robot)
    exported["q"] = drive.q
    monitor = builder.AddSystem(ClearanceMonitor(station.plant, [station.arm]))
    monitor.set_name("clearance_monitor")
    builder.Connect(station.scene_graph.get_query_output_port(), monitor.get_input_port())
    for name in ("min_clearance", "clearance"):
        exported[name] = monitor.GetOutputPort(name)
    ideal, sensor, extractor, features = _add_cameras(builder, scenario, station, drive,
                                                      initial_uv, len(law.s_goal), exported)
    source = builder.AddSystem(ImageTrajectorySource(law.s_goal, trajectory,
                                                      period_s=period_s))
    for name in ("features", "found"):
        exported[name] = features.GetOutputPort(name)
        builder.Connect(exported[name], ibvs.GetInputPort(name))
    for name in ("s_star", "s_star_dot", "rho_star"):
        exported[name] = source.GetOutputPort(name)
        builder.Connect(exported[name], ibvs.GetInputPort(name))
    builder.Connect(ideal.GetOutputPort("depth"), ibvs.GetInputPort("depth"))
    builder.Connect(drive.q, ibvs.GetInputPort("q"))
    for name in ("T_c", "qdot", "failure", "joint_limit"):
        exported[name] = ibvs.GetOutputPort(name)
    if drive.tau is not None:
        exported["tau"] = drive.tau
    for name, port in exported.items():
        builder.ExportOutput(port, name)
    loggers = _add_loggers(builder, exported, period_s)
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, station.scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration))
    return ServoDiagram(builder.Build(), station, drive, ideal, sensor, extractor, source,
                        ibvs, visualizer, loggers)


def _add_cameras(builder, scenario: Scenario, station: Station, drive: ArmDrive, initial_uv,
                 n: int, exported: dict):
    """(ideal camera, sensor, extractor, the features' system): the IdealCamera (the ground
    truth, and the features in ideal mode) and, rendered, the true camera's RgbdSensor,
    the FeatureExtractor and (truth.label_image) the LabelVisibility; their ports are
    added to ``exported``."""
    plant, period_s, vision = station.plant, scenario.camera.period_s, scenario.vision
    ideal = builder.AddSystem(IdealCamera(
        exact_camera(scenario), plant, station.frame_C, station.X_WT, period_s=period_s,
        noise_px=scenario.noise_px, noise_seed=scenario.noise_seed))
    builder.Connect(drive.q, ideal.GetInputPort("q"))
    for name in ("X_WC", "view", "depth"):
        exported[name] = ideal.GetOutputPort(name)
    if scenario.run.mode != "rendered":
        return ideal, None, None, ideal
    sensor = add_camera(builder, station.scene_graph, plant, station.frame_C,  # the true one
                        scenario.true_intrinsics(), X_PC=scenario.X_CC_true(),
                        engine=scenario.truth.renderer)
    extractor = builder.AddSystem(FeatureExtractor(
        initial_uv, period_s=period_s, threshold=vision.threshold_gray,
        min_area_px=vision.min_area_px, max_area_px=vision.max_area_px,
        gate_px=vision.gate_px, noise_px=scenario.noise_px, noise_seed=scenario.noise_seed))
    builder.Connect(sensor.color_image_output_port(), extractor.color_image_input_port())
    exported["color_image"] = sensor.color_image_output_port()
    exported["label_image"] = sensor.label_image_output_port()
    if scenario.truth.label_image:  # the label image rendered every frame
        visibility = builder.AddSystem(LabelVisibility(n))
        builder.Connect(exported["label_image"], visibility.GetInputPort("label_image"))
        builder.Connect(ideal.GetOutputPort("view"), visibility.GetInputPort("view"))
        exported["visible_fraction"] = visibility.get_output_port()
    return ideal, sensor, extractor, extractor


def _add_loggers(builder, exported: dict, period_s: float) -> dict:
    """The per-frame loggers of :data:`LOGGED_VECTORS` and :data:`LOGGED_ABSTRACT`."""
    loggers = {name: LogVectorOutput(exported[name], builder, period_s)
               for name in LOGGED_VECTORS if name in exported}
    for name, model in LOGGED_ABSTRACT:
        loggers[name] = builder.AddSystem(AbstractLogger(model, period_s))
        loggers[name].set_name(f"{name}_logger")
        builder.Connect(exported[name], loggers[name].get_input_port())
    return loggers
