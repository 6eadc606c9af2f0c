"""The arm's closed-form inverse kinematics (ivs_drake.core.ur_ik, ivs_drake.drake.analytic_ik)
against the plant's own forward kinematics: joint vectors drawn at random (and near the
wrist, elbow and shoulder singularities) are put through Drake's forward kinematics, and
the closed form must give them back, with every solution it calls valid putting the camera
at the pose. Two arms: the UR5e on the paper's base, and a plant with the UR10e's DH lengths,
a turned base and a tilted camera mount (the parameters are read from the plant)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from ivs_drake.core.ur_ik import BRANCH_SIGNS
from ivs_drake.drake.analytic_ik import AnalyticIK
from ivs_drake.drake.arm import UR5E_URDF, ArmKinematics, camera_frame
from ivs_drake.drake.kinematics import camera_jacobian, camera_pose
from ivs_drake.scenario import load_scenario

# The UR5e's DH lengths (m, models/ur5e.urdf), signed as in DH.
A2, A3, D5 = -0.425, -0.3922, 0.0997
HALF_PI = repr(math.pi / 2)
# The UR10e's DH lengths on the UR5e's joints, the camera mount tilted and offset.
UR10E_ORIGINS = {
    "shoulder_lift_joint": ("0 0 0.1807", f"{HALF_PI} 0 0"),
    "elbow_joint": ("-0.6127 0 0", "0 0 0"),
    "wrist_1_joint": ("-0.57155 0 0", "0 0 0"),
    "wrist_2_joint": ("0 0 0.17415", f"{HALF_PI} 0 0"),
    "wrist_3_joint": ("0 0 0.11985", f"-{HALF_PI} 0 0"),
    "tool0_joint": ("0 0 0.11655", "0 0 0"),
    "camera_joint": ("0.02 -0.03 0.06", "0.2 -0.1 0.5"),
}


def _urdf(origins=None, axes=None) -> str:
    """models/ur5e.urdf with the origins {joint: (xyz, rpy)} and axes {joint: xyz} given."""
    robot = ET.fromstring(UR5E_URDF.read_text())
    for joint in robot.findall("joint"):
        name = joint.get("name")
        if name in (origins or {}):
            joint.find("origin").attrib.update(zip(("xyz", "rpy"), origins[name]))
        if name in (axes or {}):
            joint.find("axis").set("xyz", axes[name])
    return ET.tostring(robot, encoding="unicode")


class _Arm:
    """An arm parsed from URDF text, its base_link welded at X_WBase: what AnalyticIK
    reads of an ArmKinematics (plant, arm, context, frame_C), its camera_pose and jacobian."""

    def __init__(self, urdf: str, X_WBase: RigidTransform):
        self.plant = MultibodyPlant(time_step=0.0)
        (self.arm,) = Parser(self.plant).AddModelsFromString(urdf, "urdf")
        self.plant.WeldFrames(self.plant.world_frame(),
                              self.plant.GetFrameByName("base_link", self.arm), X_WBase)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.frame_C = camera_frame(self.plant, self.arm)

    def camera_pose(self, q) -> np.ndarray:
        self.plant.SetPositions(self.context, q)
        return camera_pose(self.plant, self.context, self.frame_C)

    def jacobian(self, q) -> np.ndarray:
        self.plant.SetPositions(self.context, q)
        return camera_jacobian(self.plant, self.context, self.frame_C)


@pytest.fixture(scope="module")
def ur5e():
    return ArmKinematics(RigidTransform(load_scenario("paper").robot.X_WBase.X()))


@pytest.fixture(scope="module")
def ur10e():
    X_WBase = RigidTransform(RollPitchYaw(0.3, -0.2, 2.0), [0.4, -0.3, 0.2])
    return _Arm(_urdf(UR10E_ORIGINS), X_WBase)


@pytest.fixture(scope="module", params=["ur5e", "ur10e"])
def arm(request):
    return request.getfixturevalue(request.param)


def _random_joints(rng, n) -> np.ndarray:
    """(n, 6) joints uniform within the UR5e's limits (+-2 pi, the elbow +-pi)."""
    q = rng.uniform(-2 * np.pi, 2 * np.pi, size=(n, 6))
    q[:, 2] /= 2
    return q


def _near_singular_joints(rng) -> np.ndarray:
    """(48, 6): 16 joint vectors 1e-6 or 1e-8 rad from the wrist singularity (sin q5 = 0),
    16 1e-5 or 1e-7 rad from the elbow's (straight or folded), 16 with the wrist-3 centre
    1e-6 or 1e-8 m off the plane through the pan axis normal to z1 (the shoulder's
    singularity, where the two pans meet: a2 cos q2 + a3 cos(q2 + q3) + d5 sin(q2 + q3 + q4)
    = x1 . (O5 - O1), written from the UR5e's DH)."""
    rows = []
    for q5 in (1e-6, -1e-8, np.pi - 1e-6, -np.pi + 1e-8):
        rows += [np.r_[q[:4], q5, q[5]] for q in _random_joints(rng, 4)]
    for q3 in (1e-5, -1e-7, np.pi - 1e-5, -np.pi + 1e-7):
        rows += [np.r_[q[:2], q3, q[3:]] for q in _random_joints(rng, 4)]
    for q in _random_joints(rng, 400):
        planar = A2 * np.cos(q[1]) + A3 * np.cos(q[1] + q[2])
        for offset in (1e-6, -1e-8):
            if abs(offset - planar) < 0.9 * D5 and len(rows) < 48:
                q[3] = np.arcsin((offset - planar) / D5) - q[1] - q[2]
                rows.append(q.copy())
    return np.array(rows)


def _wrapped(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _pose_errors(X_A, X_B) -> tuple[float, float]:
    """(|p_A - p_B| (m), the angle of R_A^T R_B (rad)) of two (4, 4) poses."""
    chord = np.linalg.norm(X_A[:3, :3] - X_B[:3, :3]) / (2 * math.sqrt(2))
    return float(np.linalg.norm(X_A[:3, 3] - X_B[:3, 3])), 2 * math.asin(min(chord, 1.0))


def test_one_of_the_eight_solutions_is_the_joints_the_pose_was_made_from(arm):
    """To 1e-9 rad where the pose determines the joints so finely; nearer a singularity (the
    camera Jacobian's smallest singular value sigma_min below 4 eps / 1e-9, some of the
    random joints too), to what the pose's rounding leaves: 4 eps / sigma_min (the error
    lies along the singular direction, where the joints move the camera least)."""
    rng = np.random.default_rng(7)
    q = _random_joints(rng, 300)
    if isinstance(arm, ArmKinematics):  # the near-singular joints are the UR5e's
        q = np.vstack([q, _near_singular_joints(rng)])
        assert len(q) == 300 + 3 * 16
    Q, valid = AnalyticIK(arm).solve(np.array([arm.camera_pose(qi) for qi in q]))
    assert Q.shape == (len(q), 8, 6) and valid.shape == (len(q), 8)
    error = np.abs(_wrapped(Q - q[:, None])).max(axis=2)  # NaN where not valid
    best = np.nanargmin(error, axis=1)
    assert valid[np.arange(len(q)), best].all()
    sigma_min = np.array([np.linalg.svd(arm.jacobian(qi), compute_uv=False)[-1] for qi in q])
    bound = np.maximum(1e-9, 4 * np.finfo(float).eps / sigma_min)
    assert (error[np.arange(len(q)), best] <= bound).all()
    assert (bound[:300] == 1e-9).mean() > 0.95  # most random joints: 1e-9 rad


def test_every_valid_solution_puts_the_camera_at_the_pose(arm):
    rng = np.random.default_rng(8)
    q = np.vstack([_random_joints(rng, 100), _near_singular_joints(rng)[::2]])
    X_WC = np.array([arm.camera_pose(qi) for qi in q])
    Q, valid = AnalyticIK(arm).solve(X_WC)
    assert valid.sum() > 4 * len(q)  # most poses have many solutions
    assert np.isnan(Q[~valid]).all() and np.abs(Q[valid]).max() <= np.pi  # finite, [-pi, pi]
    errors = np.array([_pose_errors(arm.camera_pose(Q[i, k]), X_WC[i])
                       for i, k in np.argwhere(valid)])
    assert errors[:, 0].max() < 1e-9 and errors[:, 1].max() < 1e-9


def test_the_branch_of_joints_is_the_solution_equal_to_them(ur5e):
    ik = AnalyticIK(ur5e)
    q = _random_joints(np.random.default_rng(9), 200)
    Q, _ = ik.solve(np.array([ur5e.camera_pose(qi) for qi in q]))
    equal = np.nanargmin(np.abs(_wrapped(Q - q[:, None])).max(axis=2), axis=1)
    branches = [ik.branch_of(qi) for qi in q]
    np.testing.assert_array_equal(branches, equal)
    np.testing.assert_array_equal(BRANCH_SIGNS[branches, 1], np.where(np.sin(q[:, 2]) >= 0, 1, -1))
    np.testing.assert_array_equal(BRANCH_SIGNS[branches, 2], np.where(np.sin(q[:, 4]) >= 0, 1, -1))
    assert len(set(branches)) == 8


def _clear_of_branch_edges(q) -> bool:
    """Whether the joints q (6,) are well inside their branch: the wrist and elbow 0.2 from
    sin 0, the wrist-3 centre 2 cm off the shoulder's singular plane (UR5e DH)."""
    x1_O5 = A2 * np.cos(q[1]) + A3 * np.cos(q[1] + q[2]) + D5 * np.sin(q[1:4].sum())
    return abs(np.sin(q[2])) > 0.2 and abs(np.sin(q[4])) > 0.2 and abs(x1_O5) > 0.02


def test_the_branch_call_gives_back_the_joints_of_poses_near_the_reference(ur5e):
    """q_ref's joints anywhere in their +-2 pi, the poses those of q_ref + a step of up to
    0.01 rad a joint: the joints come back as they were, not wrapped into [-pi, pi)."""
    ik = AnalyticIK(ur5e)
    rng = np.random.default_rng(10)
    q_refs = [q for q in _random_joints(rng, 80) if _clear_of_branch_edges(q)
              and (np.abs(q) < ik.q_max - 0.05).all()][:20]
    assert len(q_refs) == 20 and np.abs(np.array(q_refs)).max() > 5.0
    for q_ref in q_refs:
        q = q_ref + np.vstack([np.zeros(6), rng.uniform(-0.01, 0.01, size=(5, 6))])
        got, ok = ik.solve_branch(np.array([ur5e.camera_pose(qi) for qi in q]), q_ref,
                                  limit_margin_rad=0.0)
        assert ok.all()
        np.testing.assert_allclose(got, q, rtol=0, atol=1e-9)


def test_the_branch_call_refuses_joints_within_the_margin_of_a_limit(ur5e):
    ik = AnalyticIK(ur5e)
    q_ref = np.array([2 * np.pi - 0.05, -1.2, np.pi - 0.08, -1.0, 1.2, 0.3])
    X_WC = ur5e.camera_pose(q_ref)[None]
    for margin, ok in ((0.0, True), (0.04, True), (0.06, False), (0.1, False)):
        got, verdict = ik.solve_branch(X_WC, q_ref, limit_margin_rad=margin)
        np.testing.assert_allclose(got[0], q_ref, atol=1e-9)
        assert verdict[0] == ok, margin
    beyond = q_ref.copy()
    beyond[0] = 0.03  # the pan's value nearest q_ref: 2 pi + 0.03, beyond its limit 2 pi:
    # the turn the other way (0.03 itself, within the limits) is the one given
    got, verdict = ik.solve_branch(ur5e.camera_pose(beyond)[None], q_ref, limit_margin_rad=0.0)
    assert got[0, 0] == pytest.approx(0.03, abs=1e-9) and verdict[0]
    np.testing.assert_allclose(ur5e.camera_pose(got[0]), ur5e.camera_pose(beyond), atol=1e-9)
    with pytest.raises(ValueError, match="limit_margin_rad"):
        ik.solve_branch(X_WC, q_ref, limit_margin_rad=-0.1)


def test_a_pose_beyond_the_reach_has_no_solution(ur5e):
    """The elbow straight (q3 = 0): the pose moved 1 mm toward the shoulder is reached on
    q's branch, 1 mm away from it not; 2 m away, on no branch."""
    ik = AnalyticIK(ur5e)
    q = np.array([0.4, -0.9, 0.0, -1.1, 1.3, 0.2])
    X_WC = ur5e.camera_pose(q)
    O1, O3 = ur5e.body_origins(q, ["upper_arm_link", "wrist_1_link"])
    outward = (O3 - O1) / np.linalg.norm(O3 - O1)
    moved = np.repeat(X_WC[None], 4, axis=0)
    for i, shift_m in enumerate((0.0, -1e-3, 1e-3, 2.0)):
        moved[i, :3, 3] += shift_m * outward
    got, ok = ik.solve_branch(moved, q, limit_margin_rad=0.0)
    np.testing.assert_array_equal(ok, [True, True, False, False])
    np.testing.assert_allclose(got[0], q, atol=1e-6)  # at the edge: q3 = 0 is ill-conditioned
    assert np.isnan(got[2:]).all()
    Q, valid = ik.solve(moved[3:])
    assert not valid.any() and np.isnan(Q).all()


def test_a_singular_wrist_has_no_solution_on_its_shoulder(ur5e):
    """sin q5 = 0: z6 along the parallel axes, q4 and q6 not determined apart; the other
    shoulder branch, where z1 is another axis, still has its solutions."""
    ik = AnalyticIK(ur5e)
    q = np.array([0.4, -0.9, 1.1, -1.1, 0.0, 0.2])
    Q, valid = ik.solve(ur5e.camera_pose(q)[None])
    shoulder = BRANCH_SIGNS[:, 0] == BRANCH_SIGNS[ik.branch_of(q), 0]
    assert not valid[0, shoulder].any() and valid[0, ~shoulder].any()
    assert np.isnan(Q[0, shoulder]).all()


@pytest.mark.parametrize("origins, axes, why", [
    ({"elbow_joint": ("-0.425 0.05 0", "0 0 0")}, None, "not a DH step"),
    ({"wrist_2_joint": ("0 0 0.1333", "1.2 0 0")}, None, "alpha4"),
    ({"elbow_joint": ("-0.425 0 0.02", "0 0 0")}, None, "d2"),
    (None, {"elbow_joint": "0 1 0"}, "not \\+z"),
])
def test_an_arm_not_of_the_ur_dh_shape_is_refused(origins, axes, why):
    arm = _Arm(_urdf(origins, axes), RigidTransform())
    with pytest.raises(ValueError, match=f"AnalyticIK: .*{why}"):
        AnalyticIK(arm)


def test_poses_that_are_not_rigid_transforms_are_refused(ur5e):
    X_WC = np.repeat(np.eye(4)[None], 3, axis=0)
    X_WC[1, :3, :3] *= 1.1
    with pytest.raises(ValueError, match=r"X_WC\[1\] is not a rigid transform"):
        AnalyticIK(ur5e).solve(X_WC)
    with pytest.raises(ValueError, match=r"X_WC must have shape \(n, 4, 4\)"):
        AnalyticIK(ur5e).solve(np.eye(4))
