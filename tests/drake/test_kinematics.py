"""Camera Jacobian, joint velocities, IK and joint paths of ivs_drake.drake.kinematics.

Ground truth: central finite differences of the plant's forward kinematics, constructed
matrices with known singular values, known joint configurations (IK round trips).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.multibody.plant import MultibodyPlant

from ivs_drake.drake.arm import ArmKinematics, add_arm, camera_frame
from ivs_drake.drake.kinematics import (
    camera_jacobian,
    camera_pose,
    damped_pseudoinverse_solve,
    drake_to_paper_twist,
    joint_path,
    joint_paths,
    joint_velocities,
    paper_to_drake_twist,
    solve_ik,
)
from ivs_drake.drake.placement import (
    _segment_distance,
    check_reachability,
    clearances,
    elbow_height,
)

IK = {"tol_m": 1e-9, "tol_rad": 1e-9, "max_iters": 50}
N_Q = 6


@pytest.fixture(scope="module")
def arm():
    plant = MultibodyPlant(time_step=0.0)
    model = add_arm(plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext(), camera_frame(plant, model)


def fk(arm, q) -> np.ndarray:
    plant, ctx, frame_C = arm
    plant.SetPositions(ctx, q)
    return camera_pose(plant, ctx, frame_C)


def pose_error(X_a, X_b) -> tuple[float, float]:
    """(translation distance, rotation angle) between two 4x4 poses, plain numpy."""
    R = X_a[:3, :3].T @ X_b[:3, :3]
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    return float(np.linalg.norm(X_a[:3, 3] - X_b[:3, 3])), float(angle)


def comfortable_q(rng) -> np.ndarray:
    """A random elbow-bent, wrist-bent configuration (away from the UR singularities)."""
    q = rng.uniform(-np.pi, np.pi, N_Q)
    q[2] = rng.choice([-1, 1]) * rng.uniform(0.6, 2.4)
    q[4] = rng.choice([-1, 1]) * rng.uniform(0.6, 2.4)
    return q


# --- twist order and Jacobian ---
def test_twist_order_round_trip():
    V = np.arange(6.0)  # [w; v] in Drake's order
    assert np.array_equal(drake_to_paper_twist(V), [3, 4, 5, 0, 1, 2])
    assert np.array_equal(paper_to_drake_twist(drake_to_paper_twist(V)), V)
    with pytest.raises(ValueError, match="6 rows"):
        drake_to_paper_twist(np.zeros(5))


def test_camera_jacobian_matches_finite_differences(arm):
    rng, h = np.random.default_rng(1), 1e-6
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, N_Q)
        X = fk(arm, q)
        J = camera_jacobian(*arm)
        R_WC = X[:3, :3]
        J_fd = np.empty((6, N_Q))
        for i in range(N_Q):
            dX = (fk(arm, q + h * np.eye(N_Q)[i]) - fk(arm, q - h * np.eye(N_Q)[i])) / (2 * h)
            W = R_WC.T @ dX[:3, :3]  # [w]x in C
            J_fd[:3, i] = R_WC.T @ dX[:3, 3]  # v of C's origin, in C
            J_fd[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
        assert J.shape == (6, N_Q)
        assert np.abs(J - J_fd).max() < 1e-6


# --- damped least squares and limits (pure numpy) ---
LIMITS = {"q_min": -np.full(N_Q, 3.0), "q_max": np.full(N_Q, 3.0), "limit_margin_rad": 0.1,
          "dt_s": 0.04, "damping": 0.05, "sigma_threshold": 0.05}


def test_exact_inverse_far_from_singularity():
    rng = np.random.default_rng(2)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    J = U @ np.diag([2.0, 1.5, 1.0, 0.8, 0.5, 0.3]) @ V.T
    T_c = rng.normal(scale=0.1, size=6)
    qdot, info = joint_velocities(J, T_c, np.zeros(6), qdot_max=np.full(6, 100.0), **LIMITS)
    assert np.allclose(J @ qdot, T_c, atol=1e-12)
    assert info["damping"] == 0 and info["scale"] == 1 and not info["limit_hit"].any()
    assert info["sigma_min"] == pytest.approx(0.3)


@pytest.mark.parametrize("sigma_last", [0.0, 1e-9, 1e-4])
def test_bounded_at_singularity(sigma_last):
    rng = np.random.default_rng(3)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    J = U @ np.diag([2.0, 1.5, 1.0, 0.8, 0.5, sigma_last]) @ V.T
    T_c = U[:, 5]  # entirely along the lost direction: the worst case
    x, sigma_min, mu = damped_pseudoinverse_solve(J, T_c, damping=0.05, sigma_threshold=0.05)
    assert np.all(np.isfinite(x))
    assert np.linalg.norm(x) <= 1 / (2 * 0.05) + 1e-9
    assert mu == pytest.approx(0.05 * np.sqrt(1 - (sigma_last / 0.05) ** 2))
    assert sigma_min == pytest.approx(sigma_last, abs=1e-12)


def test_velocity_limits_keep_direction():
    rng = np.random.default_rng(4)
    J = rng.normal(size=(6, 6)) + 3 * np.eye(6)
    T_c = rng.normal(scale=10.0, size=6)
    qdot_max = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    qdot, info = joint_velocities(J, T_c, np.zeros(6), qdot_max=qdot_max, **LIMITS)
    free = np.linalg.solve(J, T_c)
    assert np.all(np.abs(qdot) <= qdot_max + 1e-12)
    assert np.isclose(np.max(np.abs(qdot) / qdot_max), 1.0)  # the binding joint is at its limit
    assert np.allclose(qdot, info["scale"] * free, atol=1e-12)  # same direction
    assert 0 < info["velocity_scale"] < 1


def test_joint_at_margin_moving_toward_limit_is_stopped():
    J = np.eye(6)
    q = np.zeros(6)
    q[2] = LIMITS["q_max"][2] - 0.05  # inside the 0.1 rad margin
    T_c = np.array([0.1, 0.2, 0.3, -0.1, 0.0, 0.1])
    qdot, info = joint_velocities(J, T_c, q, qdot_max=np.full(6, 10.0), **LIMITS)
    assert qdot[2] == 0 and info["limit_hit"][2] and info["stopped"][2]
    assert np.allclose(np.delete(qdot, 2), np.delete(T_c, 2))  # the others unaffected
    qdot, info = joint_velocities(J, -T_c, q, qdot_max=np.full(6, 10.0), **LIMITS)
    assert qdot[2] == -0.3 and not info["limit_hit"].any()  # moving away is allowed


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_step_never_crosses_joint_limits(seed):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(6, 6))
    q = rng.uniform(-3.0, 3.0, 6)
    T_c = rng.normal(scale=rng.uniform(0.1, 100.0), size=6)
    qdot_max = rng.uniform(0.5, 50.0, 6)
    qdot, info = joint_velocities(J, T_c, q, qdot_max=qdot_max, **LIMITS)
    q_next = q + qdot * LIMITS["dt_s"]
    assert np.all(q_next >= LIMITS["q_min"] - 1e-12) and np.all(q_next <= LIMITS["q_max"] + 1e-12)
    assert np.all(np.abs(qdot) <= qdot_max + 1e-12)
    assert 0 <= info["scale"] <= 1


def test_joint_velocities_rejects_bad_input():
    kwargs = dict(LIMITS, qdot_max=np.ones(6))
    with pytest.raises(ValueError, match="T_c"):
        joint_velocities(np.eye(6), [0, 0, np.nan, 0, 0, 0], np.zeros(6), **kwargs)
    with pytest.raises(ValueError, match="J must have shape"):
        joint_velocities(np.eye(5), np.zeros(6), np.zeros(5), **kwargs)
    with pytest.raises(ValueError, match="qdot_max"):
        joint_velocities(np.eye(6), np.zeros(6), np.zeros(6), **dict(kwargs, qdot_max=np.zeros(6)))


# --- inverse kinematics ---
def test_ik_round_trip(arm):
    plant, ctx, frame_C = arm
    rng = np.random.default_rng(5)
    for _ in range(10):
        q_true = comfortable_q(rng)
        X_WC = fk(arm, q_true)
        seed = q_true + rng.normal(scale=0.15, size=N_Q)
        q, ok, err = solve_ik(plant, ctx, frame_C, X_WC, seed, **IK)
        assert ok and err.iterations < 20
        dist, angle = pose_error(fk(arm, q), X_WC)
        assert dist < 1e-6 and angle < 1e-6
        q_again, _, _ = solve_ik(plant, ctx, frame_C, X_WC, seed, **IK)
        assert np.array_equal(q, q_again)  # deterministic


def test_ik_respects_limits_and_rejects_bad_pose(arm):
    plant, ctx, frame_C = arm
    q0 = np.array([0.3, -1.2, 1.4, -1.5, 1.2, 0.4])
    X_WC = fk(arm, q0)
    lo, hi = q0 - 0.01, q0 + 0.01
    q, _, _ = solve_ik(plant, ctx, frame_C, X_WC, q0 + 0.3, q_min=lo, q_max=hi, **IK)
    assert np.all(q >= lo) and np.all(q <= hi)
    bad = X_WC.copy()
    bad[:3, :3] *= 1.1
    with pytest.raises(ValueError, match="X_WC_desired"):
        solve_ik(plant, ctx, frame_C, bad, q0, **IK)


# --- joint paths ---
Q0 = np.array([0.3, -1.2, 1.4, -1.5, 1.2, 0.4])
PATH = {**IK, "limit_margin_rad": 0.3, "max_joint_step_rad": 0.3}


def line_path(arm, q0, delta_m, n):
    """Camera poses translating by delta_m (world) from FK(q0), orientation fixed."""
    X0 = fk(arm, q0)
    X = np.repeat(X0[None], n, axis=0)
    X[:, :3, 3] += np.linspace(0, 1, n)[:, None] * np.asarray(delta_m)
    return X


def test_joint_path_straight_line_ok(arm):
    plant, ctx, frame_C = arm
    X_path = line_path(arm, Q0, [0.1, -0.1, 0.05], 20)
    q_path, status, message = joint_path(plant, ctx, frame_C, X_path, Q0, **PATH)
    assert status == "ok", message
    assert q_path.shape == (20, N_Q)
    for q, X in zip(q_path, X_path):
        dist, angle = pose_error(fk(arm, q), X)
        assert dist < 1e-6 and angle < 1e-6
    assert np.abs(np.diff(q_path, axis=0)).max() < 0.3


def test_joint_path_out_of_workspace_unreachable(arm):
    plant, ctx, frame_C = arm
    X_path = line_path(arm, Q0, [1.5, 0.0, 0.0], 30)
    q_path, status, message = joint_path(plant, ctx, frame_C, X_path, Q0, **PATH)
    assert status == "unreachable", message
    assert 0 < len(q_path) < 30
    assert np.linalg.norm(X_path[len(q_path)][:3, 3]) > 0.8  # the failing pose is out of reach


def test_joint_path_tight_limits_joint_limit(arm):
    plant, ctx, frame_C = arm
    X_path = line_path(arm, Q0, [0.1, -0.1, 0.05], 20)
    kwargs = dict(PATH, q_min=Q0 - 0.35, q_max=Q0 + 0.35)
    _, status, message = joint_path(plant, ctx, frame_C, X_path, Q0, **kwargs)
    assert status == "joint_limit", message
    kwargs = dict(PATH, q_min=Q0 - 0.05, q_max=Q0 + 0.05, limit_margin_rad=0.0)
    _, status, message = joint_path(plant, ctx, frame_C, X_path, Q0, **kwargs)
    assert status == "joint_limit" and "beyond the joint limits" in message


def test_joint_path_branch_switch_unreachable(arm):
    plant, ctx, frame_C = arm
    X_path = line_path(arm, Q0, [0.1, -0.1, 0.05], 3)
    _, status, message = joint_path(plant, ctx, frame_C, X_path, Q0,
                                    **dict(PATH, max_joint_step_rad=1e-3))
    assert status == "unreachable" and "branch switch" in message


# --- placement geometry helpers ---
def test_segment_distance_against_sampling():
    rng = np.random.default_rng(6)
    t = np.linspace(0, 1, 2001)[:, None]
    for _ in range(20):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        a, b = p0 + t * (p1 - p0), q0 + t * (q1 - q0)
        brute = np.min(np.linalg.norm(a[::10, None] - b[None, ::10], axis=2))
        assert _segment_distance(p0, p1, q0, q1) == pytest.approx(brute, abs=2e-3)
    assert _segment_distance(np.zeros(3), np.zeros(3), np.array([1.0, -1, 2]),
                             np.array([1.0, 1, 2])) == pytest.approx(np.sqrt(5))


def test_elbow_height_and_clearances():
    # shoulder at origin, wrist 1 m along x, elbow 0.2 m above / below the line
    pts = np.array([[0, 0, -0.2], [0, 0, 0], [0.5, 0, 0.2], [1, 0, 0], [1, 0, -0.1],
                    [1, 0, -0.2], [1, 0, -0.3]], dtype=float)
    assert elbow_height(pts) == pytest.approx(0.2)
    down = pts.copy()
    down[2, 2] = -0.2
    assert elbow_height(down) == pytest.approx(-0.2)
    cam, sight = clearances(pts, np.array([[1.0, 0.0, -1.0]]))
    assert cam == pytest.approx(np.hypot(0.3, 0.0))  # camera 0.3 m below wrist 1
    assert sight <= cam


def test_check_reachability_grades_a_simple_path(arm):
    model = ArmKinematics()
    q0 = np.array([1.4, -1.2, 1.4, -1.8, -1.4, 0.0])  # elbow up, camera looking down-forward
    X_path = line_path(arm, q0, [0.05, 0.05, 0.0], 5)
    p_BM = X_path[0][:3, 3] + X_path[0][:3, 2] * 0.5  # a mark 0.5 m along the optical axis
    grade = check_reachability(model, X_path, p_BM[None], ik=IK, max_joint_step_rad=0.3)
    assert grade.status == "ok", grade.message
    assert grade.q_path.shape == (5, N_Q) and grade.elbow_height_m > 0
    far = line_path(arm, q0, [3.0, 0.0, 0.0], 3)
    assert check_reachability(model, far, p_BM[None], ik=IK,
                              max_joint_step_rad=0.3).status == "unreachable"


# --- the unchecked IK kernel against the textbook loop ---
def _reference_ik(plant, ctx, frame_C, X_WC, q_seed, tol_m, tol_rad, max_iters, lo, hi,
                  damping=1e-2, sigma_threshold=1e-2, max_step_rad=0.5):
    """solve_ik written with the validated public functions, as it was before its kernel:
    the loop the kernel must reproduce bit for bit."""
    from pydrake.math import RigidTransform

    X_d = RigidTransform(X_WC)
    q = np.clip(np.asarray(q_seed, dtype=float), lo, hi)
    for it in range(max_iters + 1):
        plant.SetPositions(ctx, q)
        X_CCd = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame_C).InvertAndCompose(
            X_d)
        aa = X_CCd.rotation().ToAngleAxis()
        e = np.concatenate([X_CCd.translation(), aa.angle() * aa.axis()])
        err_m, err_rad = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if err_m <= tol_m and err_rad <= tol_rad:
            return q, True, (err_m, err_rad, it)
        if it == max_iters:
            break
        dq, _, _ = damped_pseudoinverse_solve(camera_jacobian(plant, ctx, frame_C), e,
                                              damping=damping, sigma_threshold=sigma_threshold)
        biggest = np.abs(dq).max()
        if biggest > max_step_rad:
            dq *= max_step_rad / biggest
        q = np.clip(q + dq, lo, hi)
    return q, False, (err_m, err_rad, max_iters)


def test_ik_kernel_is_the_reference_loop_bit_for_bit(arm):
    """Converging, crawling (few iterations allowed), clamped by tight limits, far seeds
    (steps capped): the same q, verdict and residual as the textbook loop."""
    plant, ctx, frame_C = arm
    rng = np.random.default_rng(8)
    lo0, hi0 = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    for k in range(24):
        q_true = comfortable_q(rng)
        X_WC = fk(arm, q_true)
        seed = q_true + rng.normal(scale=[0.05, 0.3, 1.5][k % 3], size=N_Q)
        lo, hi = (q_true - 0.02, q_true + 0.02) if k % 4 == 3 else (lo0, hi0)
        tol, iters = (1e-6, 100) if k % 2 else (1e-12, 3)
        q, ok, err = solve_ik(plant, ctx, frame_C, X_WC, seed, tol_m=tol, tol_rad=tol,
                              max_iters=iters, q_min=lo, q_max=hi)
        q_ref, ok_ref, err_ref = _reference_ik(plant, ctx, frame_C, X_WC, seed, tol, tol, iters,
                                               lo, hi)
        assert np.array_equal(q, q_ref) and ok == ok_ref and tuple(err) == err_ref


def test_joint_path_is_solve_ik_pose_after_pose(arm):
    plant, ctx, frame_C = arm
    X_path = line_path(arm, Q0, [0.1, -0.1, 0.05], 12)
    q_path, status, _ = joint_path(plant, ctx, frame_C, X_path, Q0, **PATH)
    assert status == "ok"
    q = Q0
    for X, q_k in zip(X_path, q_path):
        q = solve_ik(plant, ctx, frame_C, X, q, **IK)[0]
        assert np.array_equal(q, q_k)


def test_ik_and_paths_refuse_bad_arguments(arm):
    plant, ctx, frame_C = arm
    X = fk(arm, Q0)
    for bad, match in (({"tol_m": -1.0}, "tol_m"), ({"max_iters": 2.5}, "max_iters"),
                       ({"damping": 0.0}, "damping"), ({"max_step_rad": 0.0}, "max_step_rad")):
        with pytest.raises(ValueError, match=match):
            solve_ik(plant, ctx, frame_C, X, Q0, **{**IK, **bad})
    path = line_path(arm, Q0, [0.1, 0.0, 0.0], 4)
    path[2, :3, :3] *= 1.1
    with pytest.raises(ValueError, match=r"X_WC_path\[2\] is not a rigid transform"):
        joint_path(plant, ctx, frame_C, path, Q0, **PATH)
    with pytest.raises(ValueError, match="T must have shape"):
        damped_pseudoinverse_solve(np.eye(6), np.zeros(5), damping=0.1, sigma_threshold=0.1)


def test_joint_paths_in_lockstep_are_each_path_alone(arm):
    """Paths that succeed, leave the workspace, hit a tight limit margin or need a
    branch switch, solved together: each bit for bit as joint_path gives it alone."""
    plant, ctx, frame_C = arm
    X = np.array([line_path(arm, Q0, delta, 16) for delta in
                  ([0.1, -0.1, 0.05], [1.5, 0.0, 0.0], [0.0, 0.2, -0.1], [0.02, 0.0, 0.0])])
    X[3, 8:, :3, 3] += [0.3, 0.0, 0.0]  # a jump: a large joint step
    options = dict(PATH, follow_tol_m=1e-3, follow_tol_rad=1e-3, q_min=Q0 - 0.6,
                   q_max=Q0 + 0.6)
    together = joint_paths(plant, ctx, frame_C, X, Q0, **options)
    alone = [joint_path(plant, ctx, frame_C, X_k, Q0, **options) for X_k in X]
    assert len({status for _, status, _ in alone}) >= 2  # mixed outcomes
    for (q_a, status_a, message_a), (q_b, status_b, message_b) in zip(together, alone):
        assert (status_a, message_a) == (status_b, message_b)
        assert np.array_equal(q_a, q_b)
    with pytest.raises(ValueError, match=r"X_WC_paths\[1, 3\] is not a rigid"):
        bad = X.copy()
        bad[1, 3, 3, 0] = 1.0
        joint_paths(plant, ctx, frame_C, bad, Q0, **options)


def test_damped_least_squares_stack_is_each_system_alone():
    """One call for a stack of systems (the lockstep IK) against the formula written for
    one system: the same x, sigma_min and mu bit for bit, damped or not, any shape."""
    from ivs_drake.drake.joint_velocities import _dls_stack

    def alone(J, T, damping, sigma_threshold):
        U, sigma, Vt = np.linalg.svd(J, full_matrices=False)
        s_min = float(sigma.min())
        mu2 = damping**2 * max(0.0, 1.0 - (s_min / sigma_threshold) ** 2)
        denom = sigma**2 + mu2
        gain = np.divide(sigma, denom, out=np.zeros_like(sigma), where=denom > 0)
        return Vt.T @ (gain * (U.T @ T)), s_min, float(np.sqrt(mu2))

    rng = np.random.default_rng(9)
    for shape in ((6, 6), (6, 4), (6, 1), (3, 5)):
        J = rng.normal(size=(7, *shape))
        J[0] *= 1e-3  # damped: sigma_min below the threshold
        J[1, :, -1] = 0.0  # singular
        T = rng.normal(size=(7, shape[0]))
        x, s_min, mu = _dls_stack(J, T, 0.05, 0.05)
        for k in range(len(J)):
            x_k, s_k, mu_k = alone(J[k], T[k], 0.05, 0.05)
            assert np.array_equal(x[k], x_k) and s_min[k] == s_k and mu[k] == mu_k
        assert mu[0] > 0
