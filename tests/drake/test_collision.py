"""Collision shapes, collision filters and the status "collision"
(:mod:`ivs_drake.drake.systems.clearance_monitor`).

Ground truth computed here, not by the code under test: points sampled on the shapes'
surfaces (a sampled distance is within twice the sampling step of the true one), the exact
distance of a point to an axis-aligned box, a facet-plane lower bound of the distance to a
convex prism, and the shapes' sizes read from the URDF with an XML parser.
"""

from __future__ import annotations

import copy
import itertools
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.geometry import Box, Cylinder, Role, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import ConvexHull, cKDTree

from ivs_drake.drake.arm import (
    UR5E_URDF,
    ArmKinematics,
    add_arm,
    arm_collision_filters,
    camera_frame,
)
from ivs_drake.drake.base_placement import with_placed_base
from ivs_drake.drake.pose_ik import solve_task_poses
from ivs_drake.drake.run import run_drake
from ivs_drake.drake.systems.clearance_monitor import CLEARANCE_RANGE_M, ClearanceMonitor
from ivs_drake.drake.target import MARK_PROUD_M, PLATE_THICKNESS_M, add_target, plate_prism_vertices
from ivs_drake.report.metrics import run_metrics
from ivs_drake.scenario import load_scenario, scenario_from_dict, with_overrides
from ivs_drake.scenario.robot_config import MAX_COLLISION_CLEARANCE_M
from ivs_drake.servo.supervisor import RUN_STATUSES, Supervisor

SAMPLE_STEP_M = 0.003  # surface sampling of the arm's shapes (test a)


# ------------------------------------------------------------------ independent geometry
def _surface_points(shape, X_WG: RigidTransform, step_m: float) -> np.ndarray:
    """(N, 3) points in W on the surface of a Cylinder or Box posed at X_WG, no two
    neighbours farther apart than about step_m: every surface point is within step_m of one."""
    if isinstance(shape, Cylinder):
        r, half = shape.radius(), shape.length() / 2
        angles = np.linspace(0, 2 * np.pi, max(8, int(np.ceil(2 * np.pi * r / step_m))),
                             endpoint=False)
        z = np.linspace(-half, half, max(2, int(np.ceil(2 * half / step_m)) + 1))
        side = np.stack(np.broadcast_arrays(r * np.cos(angles)[:, None],
                                            r * np.sin(angles)[:, None], z[None, :]), -1)
        rings = np.linspace(0, r, max(2, int(np.ceil(r / step_m)) + 1))
        disk = np.stack(np.broadcast_arrays((rings[:, None] * np.cos(angles)),
                                            (rings[:, None] * np.sin(angles))), -1)
        caps = [np.concatenate([disk, np.full(disk.shape[:-1] + (1,), zc)], -1)
                for zc in (-half, half)]
        p_G = np.vstack([side.reshape(-1, 3)] + [c.reshape(-1, 3) for c in caps])
    elif isinstance(shape, Box):
        p_G = _box_surface(np.array([shape.width(), shape.depth(), shape.height()]) / 2,
                           step_m)
    else:
        raise TypeError(f"no sampler for {type(shape).__name__}")
    return p_G @ X_WG.rotation().matrix().T + X_WG.translation()


def _box_surface(half, step_m: float) -> np.ndarray:
    """(N, 3) points on the surface of the box [-half, half] (3,), spacing <= step_m."""
    axes = [np.linspace(-h, h, max(2, int(np.ceil(2 * h / step_m)) + 1)) for h in half]
    faces = []
    for i in range(3):
        j, k = [a for a in range(3) if a != i]
        u, v = np.meshgrid(axes[j], axes[k], indexing="ij")
        for sign in (-1.0, 1.0):
            face = np.zeros(u.shape + (3,))
            face[..., i], face[..., j], face[..., k] = sign * half[i], u, v
            faces.append(face.reshape(-1, 3))
    return np.vstack(faces)


def _distance_to_aabb(points, lo, hi) -> np.ndarray:
    """(N,) exact Euclidean distance of each point (N, 3) to the box [lo, hi] (0 inside)."""
    gap = np.maximum(np.maximum(lo - points, 0.0), points - hi)
    return np.linalg.norm(gap, axis=1)


def _urdf_collision(link: str, name: str):
    """(origin xyz (3,), geometry element) of the link's collision element ``name``, read
    from models/ur5e.urdf with an XML parser."""
    root = ET.fromstring(UR5E_URDF.read_text())
    for element in root.find(f"link[@name='{link}']").iter("collision"):
        if element.get("name") == name:
            origin = element.find("origin")
            xyz = np.array(origin.get("xyz").split(), dtype=float)
            return xyz, element.find("geometry")[0]
    raise KeyError(name)


# ------------------------------------------------------------------ a plant with the arm
class Station:
    """The arm (and optionally the target, and hand-placed spheres on the world) on a plant
    registered with a SceneGraph, a ClearanceMonitor on its query port, at joints q."""

    def __init__(self, scenario, *, target=True, spheres=()):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.arm = add_arm(self.plant, RigidTransform(scenario.robot.X_WBase.X()))
        if target:
            add_target(self.plant, scenario, scenario.robot.X_WT.X())
        for name, radius, p_W in spheres:
            self.plant.RegisterCollisionGeometry(self.plant.world_body(), RigidTransform(p_W),
                                                 Sphere(radius), name, CoulombFriction(1, 1))
        self.plant.Finalize()
        self.monitor = builder.AddSystem(ClearanceMonitor(self.plant, [self.arm]))
        builder.Connect(self.scene_graph.get_query_output_port(), self.monitor.get_input_port())
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.inspector = self.scene_graph.model_inspector()

    def at(self, q):
        self.plant.SetPositions(self.plant.GetMyMutableContextFromRoot(self.context), q)
        return self

    def clearance(self):
        return self.monitor.GetOutputPort("clearance").Eval(
            self.monitor.GetMyContextFromRoot(self.context))

    def query(self):
        return self.scene_graph.get_query_output_port().Eval(
            self.scene_graph.GetMyContextFromRoot(self.context))

    def body(self, geometry) -> str:
        return self.plant.GetBodyFromFrameId(self.inspector.GetFrameId(geometry)).name()

    def arm_geometries(self) -> list:
        return [g for g in self.inspector.GetAllGeometryIds(Role.kProximity)
                if self.body(g) != "world"]


def _joined(plant, arm) -> set[frozenset]:
    """Pairs of body names joined by a joint (Drake filters them), and every pair of the
    bodies welded to wrist_3_link (tool0, camera_link), from the plant's joints."""
    pairs = {frozenset((plant.get_joint(i).parent_body().name(),
                        plant.get_joint(i).child_body().name()))
             for i in plant.GetJointIndices(arm)}
    pairs |= {frozenset(p) for p in itertools.combinations(
        ("wrist_3_link", "tool0", "camera_link"), 2)}
    return pairs


# ------------------------------------------------------------------ the filters
def test_the_filters_the_urdf_declares_are_applied_and_listed(paper):
    station = Station(paper, target=False)
    geometries = station.arm_geometries()
    filtered = {frozenset((station.body(a), station.body(b)))
                for a, b in itertools.combinations(geometries, 2)
                if station.body(a) != station.body(b)
                and station.inspector.CollisionFiltered(a, b)}
    declared = {frozenset(pair) for pair in arm_collision_filters()}
    assert declared == filtered - _joined(station.plant, station.arm)
    assert declared == {frozenset(p) for p in (("forearm_link", "wrist_2_link"),
                                               ("wrist_1_link", "wrist_3_link"),
                                               ("wrist_1_link", "camera_link"),
                                               ("wrist_2_link", "camera_link"))}


def test_the_filtered_pairs_cannot_touch_at_any_joint_position(paper):
    """The URDF's filters are for pairs whose gap the geometry fixes (>= 0.0197 m): over
    random joint positions within the limits, Drake's distance of each filtered pair (asked
    for that pair, filter or not) stays above 0.019 m; the watched pairs do touch."""
    station = Station(paper, target=False)
    geometries = station.arm_geometries()
    declared = {frozenset(pair) for pair in arm_collision_filters()}
    by_pair = {}
    for a, b in itertools.combinations(geometries, 2):
        key = frozenset((station.body(a), station.body(b)))
        if len(key) == 2 and key not in _joined(station.plant, station.arm):
            by_pair.setdefault(key, []).append((a, b))
    low, high = station.plant.GetPositionLowerLimits(), station.plant.GetPositionUpperLimits()
    closest = dict.fromkeys(by_pair, np.inf)
    for q in np.random.default_rng(0).uniform(low, high, (400, 6)):
        query = station.at(q).query()
        for key, pairs in by_pair.items():
            closest[key] = min(closest[key], *(
                query.ComputeSignedDistancePairClosestPoints(a, b).distance for a, b in pairs))
    assert min(closest[key] for key in declared) > 0.019
    watched = [key for key in by_pair if key not in declared]
    assert sum(closest[key] < 0 for key in watched) >= 5  # they do collide somewhere


# ------------------------------------------------------------------ (a) the built-in runs
@pytest.fixture(scope="module", params=["paper", "rotation170", "large_motion"])
def builtin_joints(request):
    scenario = with_placed_base(load_scenario(request.param))
    robot, X_WT = scenario.robot, scenario.robot.X_WT.X()
    kin = ArmKinematics(RigidTransform(robot.X_WBase.X()))
    poses = solve_task_poses(kin, robot, X_WT @ scenario.X_TC_initial(), X_WT @ scenario.X_TD())
    assert all(pose.ok for pose in poses)
    return scenario, [pose.q for pose in poses]


def test_the_builtin_runs_start_and_end_clear_of_everything(builtin_joints):
    """At the initial and desired joints: the sampled distance of every watched pair of
    the arm's shapes, and a lower bound of each shape's distance to each plate, exceed the
    clearance; the monitor's smallest distance agrees with the sampled one."""
    scenario, joints = builtin_joints
    clearance_m = scenario.robot.collision_clearance_m
    station = Station(scenario)
    declared = {frozenset(pair) for pair in arm_collision_filters()}
    joined = _joined(station.plant, station.arm) | declared
    hulls = [ConvexHull(plate_prism_vertices(v, n, front_offset_m=MARK_PROUD_M,
                                             thickness_m=PLATE_THICKNESS_M)
                        @ scenario.robot.X_WT.X()[:3, :3].T + scenario.robot.X_WT.X()[:3, 3])
             for v, n in scenario.plates()]
    for q in joints:
        query = station.at(q).query()
        points = {g: _surface_points(station.inspector.GetShape(g), query.GetPoseInWorld(g),
                                     SAMPLE_STEP_M) for g in station.arm_geometries()}
        trees = {g: cKDTree(p) for g, p in points.items()}
        sampled = min(trees[a].query(points[b], distance_upper_bound=0.2)[0].min()
                      for a, b in itertools.combinations(points, 2)
                      if frozenset((station.body(a), station.body(b))) not in joined
                      and station.body(a) != station.body(b))
        to_plates = min((p @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1).min()
                        for p in points.values() for h in hulls)  # <= the true distance
        result = station.clearance()
        assert sampled - 2 * SAMPLE_STEP_M > clearance_m and to_plates > clearance_m
        assert result.distance_m > clearance_m
        if result.name_B != "" and not result.name_B.startswith("target/"):
            assert abs(result.distance_m - sampled) < 2 * SAMPLE_STEP_M


# ------------------------------------------------------------------ (b) into a plate
X_WALL_M = 0.06  # the wall P2: the plane x = 0.06 m of T, facing -x


def _wall_scenario(arm_model="kinematic"):
    """A flat plate P1 (4 marks) and a wall P2 (1 mark) standing on it, up to 0.285 m in
    front of it, at x = X_WALL_M; the camera 0.25 m from P1, looking at it, moves along +x
    toward a goal 0.028 m from the wall: the camera body (0.03 m to its +x side) would
    enter the wall before it got there. Every mark is in view and none hidden on the way
    (the rays to P1's marks never cross x = X_WALL_M)."""
    data = copy.deepcopy(load_scenario("paper").to_dict())
    wall = [[X_WALL_M, -0.08, 0.0], [X_WALL_M, 0.08, 0.0], [X_WALL_M, 0.08, -0.285],
            [X_WALL_M, -0.08, -0.285]]
    data["target"] = {"reference_part": "P1", "mark_radius_m": 0.005, "coplanarity_tol_m": 0.001,
                      "parts": [
                          {"name": "P1", "normal_T": [0.0, 0.0, -1.0],
                           "marks": [{"id": 1, "p_TM_m": [-0.05, -0.03, 0.0]},
                                     {"id": 2, "p_TM_m": [0.03, -0.03, 0.0]},
                                     {"id": 3, "p_TM_m": [0.03, 0.03, 0.0]},
                                     {"id": 4, "p_TM_m": [-0.05, 0.035, 0.0]}],
                           "plate_T_m": [[-0.08, -0.06, 0.0], [-0.08, 0.06, 0.0],
                                         [0.055, 0.06, 0.0], [0.055, -0.06, 0.0]]},
                          {"name": "P2", "normal_T": [-1.0, 0.0, 0.0],
                           "marks": [{"id": 5, "p_TM_m": [X_WALL_M, 0.0, -0.01]}],
                           "plate_T_m": wall}]}
    data["poses"] = {
        "X_TD": {"translation_m": [X_WALL_M - 0.028, 0.0, -0.25], "thetau_rad": [0, 0, 0]},
        "X_TC_initial": {"translation_m": [X_WALL_M - 0.07, 0.0, -0.25],
                         "thetau_rad": [0, 0, 0]}}
    data.update(name="wall", d_star_estimate_m=0.25)
    data["planner"]["guarded_pairs"] = []
    data["robot"].update(q_seed_rad=None, arm_model=arm_model)
    return scenario_from_dict(data, "wall")


def _camera_to_wall_m(R_TC, p_TC) -> np.ndarray:
    """(F,) distance of the camera body (the URDF's box, sampled every 0.25 mm) to the wall
    P2's prism (front face MARK_PROUD_M behind its polygon, PLATE_THICKNESS_M thick: an
    axis-aligned box in T), at each logged camera pose."""
    xyz, box = _urdf_collision("camera_link", "camera_body")
    p_C = _box_surface(np.array(box.get("size").split(), dtype=float) / 2, 2.5e-4) + xyz
    lo = np.array([X_WALL_M + MARK_PROUD_M, -0.08, -0.285])
    hi = np.array([X_WALL_M + MARK_PROUD_M + PLATE_THICKNESS_M, 0.08, 0.0])
    return np.array([_distance_to_aabb(p_C @ R.T + p, lo, hi).min()
                     for R, p in zip(R_TC, p_TC)])


@pytest.mark.parametrize("arm_model", ["kinematic", "dynamic"])
@pytest.mark.parametrize("controller", ["ibvs-current", "pbvs"])
def test_a_camera_driven_into_a_plate_ends_the_run_collision(controller, arm_model):
    scenario = _wall_scenario(arm_model)
    clearance_m = scenario.robot.collision_clearance_m
    run = run_drake(scenario, mode="ideal", controller=controller)
    truth = _camera_to_wall_m(run.log["R_TC"], run.log["p_TC"])
    first = int(np.argmax(truth < clearance_m))
    assert truth[first] < clearance_m and truth[:first].min() > clearance_m
    assert min(truth[first - 1] - clearance_m, clearance_m - truth[first]) > 5e-4  # margins
    assert run.status == "collision", run.message
    assert len(run.log["t_s"]) == first + 1  # it ended at that frame
    assert run.message.startswith(f"t = {run.log['t_s'][first]:.2f} s (frame {first}): "
                                  f"camera_link within {truth[first]:.4f} m of target/P2_plate")
    logged = np.asarray(run.log["clearance_m"])  # the smallest over every pair
    camera = np.array([tuple(pair) == ("camera_link", "target/P2_plate")
                       for pair in run.log["clearance_pair"]])
    assert np.all(logged <= truth + 3e-4) and camera[-3:].all()
    assert np.allclose(logged[camera], truth[camera], atol=3e-4)
    metrics = run_metrics(run, scenario, mode="ideal", potentials=None,
                          controller=controller)["run"]
    assert metrics["status"] == "collision"
    assert metrics["min_clearance_m"] == pytest.approx(truth[first], abs=3e-4)
    assert metrics["min_clearance_pair"] == ["camera_link", "target/P2_plate"]


def test_without_the_clearance_the_same_run_goes_on_into_the_wall():
    """The wall stops the run only through the clearance: at 0 m the camera goes on until
    its body touches the wall (Drake's signed distance <= 0), later."""
    scenario = _wall_scenario()
    touching = with_overrides(scenario, **{"robot.collision_clearance_m": 0.0})
    run = run_drake(touching, mode="ideal", controller="ibvs-current")
    truth = _camera_to_wall_m(run.log["R_TC"], run.log["p_TC"])
    assert run.status == "collision" and "overlaps target/P2_plate" in run.message
    assert truth[:-1].min() > 0 and truth[-1] < 1e-3
    assert len(run.log["t_s"]) > len(run_drake(scenario, mode="ideal",
                                               controller="ibvs-current").log["t_s"])


# ------------------------------------------------------------------ (c) a sphere by hand
#: Sphere centres in the camera frame C and the camera body's box (the URDF's: 0.06 x 0.04
#: x 0.04 m centred at z = -0.025 m): its distance, by hand.
SPHERE_CASES = [
    ((0.0, 0.0, 0.02), 0.025),                        # in front of the front face z = -0.005
    ((0.04, 0.03, 0.01), float(np.sqrt(0.01**2 + 0.01**2 + 0.015**2))),  # off a corner
    ((0.0, 0.0, -0.012), -0.007),                     # inside, 0.007 m behind the front face
]


@pytest.mark.parametrize("p_C, centre_to_box_m", SPHERE_CASES)
def test_the_monitor_measures_a_sphere_placed_by_hand(paper, p_C, centre_to_box_m):
    radius = 0.01
    q = np.array([1.6841, -0.8826, 0.9152, -0.9514, -1.0822, -2.0644])  # paper's seed
    kin = ArmKinematics(RigidTransform(paper.robot.X_WBase.X()))
    X_WC = kin.camera_pose(q)
    p_W = X_WC[:3, :3] @ np.array(p_C) + X_WC[:3, 3]
    station = Station(paper, target=False, spheres=[("sphere", radius, p_W)]).at(q)
    xyz, box = _urdf_collision("camera_link", "camera_body")  # the case's box, checked
    assert np.allclose(xyz, [0, 0, -0.025]) and box.get("size").split() == ["0.06", "0.04",
                                                                             "0.04"]
    result = station.clearance()
    assert result.distance_m == pytest.approx(centre_to_box_m - radius, abs=1e-6)
    assert (result.name_A, result.name_B) == ("camera_link", "sphere")
    assert station.monitor.GetOutputPort("min_clearance").Eval(
        station.monitor.GetMyContextFromRoot(station.context))[0] == result.distance_m
    frame_C = camera_frame(station.plant, station.arm)  # the monitor's camera is the arm's
    assert np.allclose(frame_C.CalcPoseInWorld(station.plant.GetMyContextFromRoot(
        station.context)).GetAsMatrix4(), X_WC)


def test_beyond_its_range_the_monitor_reports_nothing(paper):
    q = np.array([1.6841, -0.8826, 0.9152, -0.9514, -1.0822, -2.0644])
    station = Station(paper, target=False).at(q)
    assert station.clearance().distance_m < CLEARANCE_RANGE_M  # base and upper arm
    far = ClearanceMonitor(station.plant, [])  # nothing watched: every pair is ignored
    context = far.CreateDefaultContext()
    far.get_input_port().FixValue(context, station.query())
    assert far.GetOutputPort("clearance").Eval(context) == (np.inf, "", "")


# ------------------------------------------------------------------ the status and its field
def test_collision_comes_before_a_lost_mark_and_only_below_the_clearance():
    s_star = np.zeros((2, 2))
    watch = Supervisor(s_star, 0.0, 0.5, 1.0, 10.0, 5.0, 0.04, collision_clearance_m=0.005)
    lost = {"found": np.array([True, False]), "outside": np.zeros(2, bool),
            "hidden": np.zeros(2, bool), "distance_m": 1.0}
    status, message = watch.check(0.4, s_star, clearance=(0.003, "forearm_link", "box"),
                                  **lost)
    assert status == "collision"
    assert message == ("t = 0.40 s (frame 10): forearm_link within 0.0030 m of box "
                       "(clearance 0.005 m)")
    assert watch.check(0.4, s_star, clearance=(0.005, "a", "b"), **lost)[0] == "feature_lost"
    no_arm = Supervisor(s_star, 0.0, 0.5, 1.0, 10.0, 5.0, 0.04)
    assert no_arm.check(0.4, s_star, clearance=(-1.0, "a", "b"), **lost)[0] == "feature_lost"
    assert "collision" in RUN_STATUSES


@pytest.mark.parametrize("value", [-0.001, MAX_COLLISION_CLEARANCE_M * 1.01, float("nan"),
                                   float("inf")])
def test_a_bad_collision_clearance_is_refused_by_name(paper, value):
    data = copy.deepcopy(paper.to_dict())
    data["robot"]["collision_clearance_m"] = value
    with pytest.raises(ValueError, match=r"^x\.yaml: robot\.collision_clearance_m: must be "
                                         r"(in \[0, 0\.05\]|finite), got "):
        scenario_from_dict(data, "x.yaml")
    assert MAX_COLLISION_CLEARANCE_M < CLEARANCE_RANGE_M  # the monitor sees that far
