"""Timing law (sec. 4) and control laws (sec. 5) against analytic cases."""

import dataclasses

import numpy as np
import pytest

from ivs_drake.core.camera import project
from ivs_drake.core.control import _pinv_times, ibvs_law, tracking_law
from ivs_drake.core.interaction import interaction_matrix_pixels
from ivs_drake.core.pose import invert_pose, transform_points, twist_displacement
from ivs_drake.core.servo_law import Reference, ServoLaw
from ivs_drake.core.timing import SampledReference, TimeScaling, knot_times, timing_law

K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])


def test_constant_step_gives_uniform_times():
    Y = np.linspace([1.0, 0, 0, 0, 0, 0], [0.0] * 6, 11)
    np.testing.assert_allclose(knot_times(Y, 0.04), 0.04 * np.arange(11), atol=1e-15)


def test_times_proportional_to_displacement():
    rng = np.random.default_rng(0)
    steps = rng.uniform(0.2, 1.0, (20, 6))
    Y = np.vstack([np.zeros(6), np.cumsum(steps, axis=0)])
    t = knot_times(Y, 0.04)
    dt = np.diff(t)
    # Delta t_{k+1} / Delta t_k = |Y_{k+2} - Y_{k+1}| / |Y_{k+1} - Y_k| (sec. 4).
    ratio = np.linalg.norm(steps[1:], axis=1) / np.linalg.norm(steps[:-1], axis=1)
    np.testing.assert_allclose(dt[1:] / dt[:-1], ratio, rtol=1e-12)
    assert dt[0] == pytest.approx(0.04)


def _random_plan(rng, N=30, n=11):
    Y = np.linspace(rng.normal(size=6), np.zeros(6), N)
    s = rng.uniform(50, 600, (N, n, 2)).cumsum(axis=0) / np.arange(1, N + 1)[:, None, None]
    rho = rng.uniform(0.9, 1.5, (N, n))
    return Y, s, rho


def test_spline_interpolates_and_is_c2_natural():
    rng = np.random.default_rng(1)
    Y, s, rho = _random_plan(rng)
    traj = timing_law(Y, s, rho, 0.04, ramp_s=0.0)  # the paper's law as is: u = t
    np.testing.assert_allclose(traj.times_s, traj.path_times_s, atol=1e-15)
    for k, t in enumerate(traj.times_s):
        np.testing.assert_allclose(traj.s_star(t), s[k], atol=1e-9)
        np.testing.assert_allclose(traj.rho_star(t), rho[k], atol=1e-12)
    h = 1e-7
    for t in traj.times_s[1:-1]:  # second derivative continuous across knots
        left, right = traj.s_spline(t - h, 2), traj.s_spline(t + h, 2)
        np.testing.assert_allclose(left, right, atol=1e-3 * (1 + np.abs(left).max()))
    np.testing.assert_allclose(traj.s_spline(0.0, 2), 0.0, atol=1e-8)  # natural end
    np.testing.assert_allclose(traj.s_spline(traj.duration_s, 2), 0.0, atol=1e-8)
    t = 0.37
    fd = (traj.s_star(t + 1e-6) - traj.s_star(t - 1e-6)) / 2e-6
    np.testing.assert_allclose(traj.s_star_dot(t), fd, rtol=1e-5, atol=1e-4)
    np.testing.assert_array_equal(traj.s_star_dot(traj.duration_s + 1.0), 0.0)
    np.testing.assert_allclose(traj.s_star(traj.duration_s + 1.0), s[-1], atol=1e-9)
    assert np.abs(traj.s_star_dot(0.0)).max() > 1.0  # without the ramps: a start at speed


@pytest.mark.parametrize("n_steps", [60, 4])  # a path longer than the ramps, a shorter one
def test_time_scaling_starts_and_ends_at_rest_and_is_c2(n_steps):
    rng = np.random.default_rng(2)
    Y, s, rho = _random_plan(rng, N=n_steps + 1)
    ramp = 1.0
    traj = timing_law(Y, s, rho, 0.04, ramp_s=ramp)
    U = traj.path_times_s[-1]
    assert traj.duration_s == pytest.approx(max(U + ramp, 2 * ramp))
    for k, t in enumerate(traj.times_s):  # the knots are still interpolated, in order
        np.testing.assert_allclose(traj.s_star(t), s[k], atol=1e-7)
        np.testing.assert_allclose(traj.rho_star(t), rho[k], atol=1e-9)
    assert np.all(np.diff(traj.times_s) > 0)
    for t in (0.0, traj.duration_s):  # at rest, zero acceleration: a continuous hand-over
        np.testing.assert_array_equal(traj.s_star_dot(t), 0.0)
        np.testing.assert_allclose(traj.s_star_ddot(t), 0.0, atol=1e-9)
    if U > ramp:  # between the ramps the paper's spacing: Delta t_k = Delta u_k
        cruise = (traj.times_s > ramp) & (traj.times_s < traj.duration_s - ramp)
        inner = np.flatnonzero(cruise[:-1] & cruise[1:])
        assert inner.size > 10
        np.testing.assert_allclose(np.diff(traj.times_s)[inner],
                                   np.diff(traj.path_times_s)[inner], rtol=1e-9, atol=1e-12)
    # C2: d2s*/dt2 continuous across the knots and the ramps' ends (left and right limits),
    # and the finite difference of ds*/dt; ds*/dt the finite difference of s*.
    h = 1e-8
    joints = [*traj.times_s[1:-1], ramp, traj.duration_s - ramp]
    for x in joints:
        left, right = traj.s_star_ddot(x - h), traj.s_star_ddot(x + h)
        np.testing.assert_allclose(left, right, atol=1e-4 * (1 + np.abs(left).max()))
    for x in (0.3 * ramp, 0.999 * ramp, 1.001 * ramp, traj.duration_s - 0.5 * ramp, 0.5 * U):
        e = 1e-6
        np.testing.assert_allclose(traj.s_star_dot(x),
                                   (traj.s_star(x + e) - traj.s_star(x - e)) / (2 * e),
                                   rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(traj.s_star_ddot(x),
                                   (traj.s_star_dot(x + e) - traj.s_star_dot(x - e)) / (2 * e),
                                   rtol=1e-4, atol=1e-1)


@pytest.mark.parametrize("ramp", [1.0, 0.0])
def test_reference_is_s_star_its_rate_and_rho_star_at_once(ramp):
    Y, s, rho = _random_plan(np.random.default_rng(3), N=30)
    traj = timing_law(Y, s, rho, 0.04, ramp_s=ramp)
    D = traj.duration_s
    for t in np.concatenate([np.linspace(-0.3, D + 0.3, 97), [0.0, ramp, D - ramp, D]]):
        reference = traj.reference(float(t))  # bit for bit the three evaluations
        np.testing.assert_array_equal(reference.s_star, traj.s_star(t))
        np.testing.assert_array_equal(reference.s_star_dot, traj.s_star_dot(t))
        np.testing.assert_array_equal(reference.rho_star, traj.rho_star(t))


@pytest.mark.parametrize(("ramp", "period"), [(1.0, 0.04), (0.0, 0.04), (1.0, 0.033)])
def test_sampled_reference_is_the_trajectory_reference_bit_for_bit(ramp, period):
    """The table of the video times, the hold after the end and every other time give
    ImageTrajectory.reference's values exactly."""
    Y, s, rho = _random_plan(np.random.default_rng(4), N=30)
    traj = timing_law(Y, s, rho, 0.04, ramp_s=ramp)
    sampled, D = SampledReference(traj, period), traj.duration_s
    video_times = [k * period for k in range(int((D + 1.0) / period))]  # past the end too
    others = np.concatenate([np.linspace(-0.3, D + 0.3, 41), [D, 0.5 * period]])
    for t in (*video_times, *others.tolist()):
        got, expected = sampled.reference(t), traj.reference(t)
        for name in ("s_star", "s_star_dot", "rho_star"):
            np.testing.assert_array_equal(getattr(got, name), getattr(expected, name),
                                          err_msg=f"{name} at t = {t}")
    assert not sampled.reference(period).s_star.flags.writeable  # the table is shared
    with pytest.raises(ValueError, match="period_s"):
        SampledReference(traj, 0.0)

@pytest.mark.parametrize(("U", "ramp"), [(7.3, 1.0), (0.6, 1.0), (2.0, 0.0), (0.0, 1.0)])
def test_time_scaling_one_time_is_the_array_at_that_time(U, ramp):
    """u(t) for one t (scalar arithmetic, the loops' case) is u of an array at that t."""
    scaling = TimeScaling(U, ramp)
    D = scaling.duration_s
    t = np.concatenate([np.linspace(-0.5, D + 0.5, 301), [0.0, ramp, D - ramp, D, D + 1e-12]])
    for order in (0, 1, 2):
        values = scaling.u(t, order)
        for t_k, value in zip(t, values):
            assert scaling.u(float(t_k), order) == pytest.approx(value, rel=1e-15, abs=1e-15)
            assert scaling.u(np.float64(t_k), order) == pytest.approx(value, rel=1e-15, abs=1e-15)
    with pytest.raises(ValueError, match="order must be 0, 1 or 2"):
        scaling.u(0.5, 3)


def test_timing_bad_input():
    Y = np.zeros((3, 6))
    with pytest.raises(ValueError, match="repeated"):
        knot_times(Y, 0.04)
    with pytest.raises(ValueError, match="period_s"):
        knot_times(np.eye(6)[:2], 0.0)
    with pytest.raises(ValueError, match="shape"):
        timing_law(np.eye(6)[:2], np.zeros((3, 4, 2)), np.ones((3, 4)), 0.04)


def _scene(rng, n=6):
    return np.column_stack([rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(0.5, 1.0, n)])


def test_tracking_law_reproduces_the_motion_of_the_trajectory():
    """With s = s*(t), T_c must be the twist that moves s* at ds*/dt."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        p_C = _scene(rng)
        T_true = rng.normal(size=6) * [0.1, 0.1, 0.1, 0.2, 0.2, 0.2]
        s_star = project(p_C, K)
        s_star_dot = (interaction_matrix_pixels(s_star, p_C[:, 2], K) @ T_true).reshape(-1, 2)
        d_star = 0.6
        T_c = tracking_law(s_star, s_star, s_star_dot, p_C[:, 2] / d_star, d_star, K, 5.0)
        np.testing.assert_allclose(T_c, T_true, atol=1e-9)


def test_ibvs_law_decreases_the_error_exponentially():
    rng = np.random.default_rng(3)
    for law in ("current", "desired", "mean"):
        p_C = _scene(rng)
        s_star = project(p_C, K)
        X = twist_displacement(rng.normal(size=6) * 0.02, 1.0)
        p_C2 = transform_points(invert_pose(X), p_C)
        s = project(p_C2, K)
        T_c = ibvs_law(s, s_star, p_C2[:, 2], p_C[:, 2], K, 2.0, law)
        dt = 1e-6
        s_next = project(transform_points(invert_pose(twist_displacement(T_c, dt)), p_C2), K)
        e, e_next = (s - s_star).ravel(), (s_next - s_star).ravel()
        # d|e|^2/dt < 0: the error decreases (exactly -2 lambda |e|^2 when e is in range(L)).
        assert np.dot(e, (e_next - e) / dt) < 0


def _servo_case(law, rng):
    """A ServoLaw and one frame (s, reference, Z) of a random scene."""
    p_C, p_C_goal = _scene(rng, 11), _scene(rng, 11)
    s_goal, d_star = project(p_C_goal, K), 0.6
    reference = Reference(project(p_C, K) + 3.0, rng.normal(size=(11, 2)),
                          p_C[:, 2] / d_star)
    servo = ServoLaw(law, K, 2.0, d_star, s_goal, p_C_goal[:, 2])
    return servo, project(p_C, K), reference, p_C[:, 2]


@pytest.mark.parametrize("law", ["planned", "ibvs-current", "ibvs-desired", "ibvs-mean"])
def test_servo_law_twist_is_the_checked_law_bit_for_bit(law):
    """ServoLaw.twist runs the unchecked kernels: the same twist as the public laws."""
    servo, s, reference, Z = _servo_case(law, np.random.default_rng(5))
    T_c, failure = servo.twist(s, np.ones(11, bool), reference, Z)
    expected = (tracking_law(s, reference.s_star, reference.s_star_dot, reference.rho_star,
                             servo.d_star_est_m, K, 2.0) if law == "planned" else
                ibvs_law(s, servo.s_goal, Z, servo.Z_goal, K, 2.0, law.removeprefix("ibvs-")))
    assert failure == ""
    np.testing.assert_array_equal(T_c, expected)


def test_prepared_models_give_the_same_twists_without_a_new_factorization(monkeypatch):
    """ServoLaw.prepare factors L at a batch of references: the twist at each is bit for
    bit the unprepared law's, computed without a new interaction matrix or SVD; a
    reference not prepared is still computed from scratch."""
    from ivs_drake.core import control

    rng = np.random.default_rng(8)
    servo, s, _, _ = _servo_case("planned", rng)
    references = [Reference(project(_scene(rng, 11), K), rng.normal(size=(11, 2)),
                            rng.uniform(0.5, 2.0, 11)) for _ in range(7)]
    expected = [servo.twist(s, np.ones(11, bool), reference)[0] for reference in references]
    prepared = dataclasses.replace(servo)
    prepared.prepare(references)
    with monkeypatch.context() as patch:
        patch.setattr(control, "interaction_matrix_pixels_unchecked", None)  # not called
        patch.setattr(control.np.linalg, "svd", None)
        for reference, T_c in zip(references, expected):
            np.testing.assert_array_equal(prepared.twist(s, np.ones(11, bool), reference)[0],
                                          T_c)
    other = Reference(references[0].s_star + 1.0, references[0].s_star_dot,
                      references[0].rho_star)
    np.testing.assert_array_equal(prepared.twist(s, np.ones(11, bool), other)[0],
                                  servo.twist(s, np.ones(11, bool), other)[0])


def test_servo_law_refuses_bad_parameters_and_a_non_finite_frame():
    servo, s, reference, Z = _servo_case("planned", np.random.default_rng(6))
    for change, match in (({"lambda_per_s": 0.0}, "lambda_per_s"),
                          ({"d_star_est_m": np.nan}, "d_star_est_m"),
                          ({"Z_goal": -servo.Z_goal}, "Z_goal"),
                          ({"s_goal": servo.s_goal[:5]}, "same number"),
                          ({"K": np.eye(2)}, "K|intrinsic")):
        with pytest.raises(ValueError, match=match):
            dataclasses.replace(servo, **change)
    s[3] = np.nan  # a mark said to be found with no position
    with pytest.raises(ValueError, match="non-finite twist"):
        servo.twist(s, np.ones(11, bool), reference, Z)
    with pytest.raises(ValueError, match="depths Z"):
        dataclasses.replace(servo, law="ibvs-current").twist(s, np.ones(11, bool), reference)

def test_pinv_times_is_the_pseudo_inverse_times_the_error():
    """L^+ e by one SVD equals np.linalg.pinv(L) @ e, also for a rank-deficient L."""
    rng = np.random.default_rng(4)
    for rank in (6, 5, 3, 0):
        L = rng.normal(size=(22, rank)) @ rng.normal(size=(rank, 6)) if rank else np.zeros((22, 6))
        e = rng.normal(size=22)
        np.testing.assert_allclose(_pinv_times(L, e), np.linalg.pinv(L) @ e, rtol=1e-10,
                                   atol=1e-12)


def test_twist_displacement_matches_small_steps():
    T_c = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.4])
    X = np.eye(4)
    for _ in range(100):
        X = X @ twist_displacement(T_c, 1e-2)
    np.testing.assert_allclose(X, twist_displacement(T_c, 1.0), atol=1e-10)


def test_control_bad_input():
    with pytest.raises(ValueError, match="lambda_per_s"):
        tracking_law(np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)), np.ones(4), 1.0, K, -1)
    with pytest.raises(ValueError, match="same number"):
        ibvs_law(np.zeros((4, 2)), np.zeros((3, 2)), np.ones(4), np.ones(3), K, 1.0)
    with pytest.raises(ValueError, match="law must be"):
        ibvs_law(np.zeros((4, 2)), np.zeros((4, 2)), np.ones(4), np.ones(4), K, 1.0, "magic")
