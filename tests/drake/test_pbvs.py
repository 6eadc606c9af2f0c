"""PBVS from the scaled reconstruction: the law against analytic motion (exponential decay,
straight line), closed-loop runs (ideal loop and Drake), reconstruction failure -> status."""

import numpy as np
import pytest

from ivs_drake.core import builtin_laws
from ivs_drake.core.control import pbvs_from_images, pbvs_law
from ivs_drake.core.pose import invert_pose, make_pose, twist_displacement
from ivs_drake.core.rotation import rotation_from_thetau, thetau_from_rotation
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.ideal_loop import RUN_STATUSES, run_ideal

FAILURES = set(RUN_STATUSES) - {"converged"}
# A moderate displacement from which PBVS converges: R_DC = exp([tu]_x), p_DC (metres, in D).
MODERATE_TU, MODERATE_P_DC = [0.05, -0.1, 0.3], [0.03, -0.02, -0.2]


@pytest.fixture(scope="module")
def moderate(paper):
    X_TC = paper.X_TD() @ make_pose(rotation_from_thetau(MODERATE_TU), MODERATE_P_DC)
    return with_overrides(paper, **{
        "poses.X_TC_initial.translation_m": X_TC[:3, 3].tolist(),
        "poses.X_TC_initial.thetau_rad": thetau_from_rotation(X_TC[:3, :3]).tolist()})


def _random_pose(rng):
    axis = rng.standard_normal(3)
    thetau = rng.uniform(0.3, 2.8) * axis / np.linalg.norm(axis)
    return rotation_from_thetau(thetau), rng.uniform(-0.3, 0.3, 3)


def test_law_gives_the_imposed_derivatives():
    """Finite differences of the exact motion: dp_DC/dt = -lambda p_DC, d(theta u)/dt =
    -lambda theta u, and the d* estimate scales the translation only."""
    rng = np.random.default_rng(0)
    lam, d_star, dt = 2.0, 0.5, 1e-7
    for _ in range(20):
        R_DC, p_DC = _random_pose(rng)
        T_c = pbvs_law(R_DC, p_DC / d_star, d_star, lam)
        X_next = make_pose(R_DC, p_DC) @ twist_displacement(T_c, dt)
        dp = (X_next[:3, 3] - p_DC) / dt
        dtu = (thetau_from_rotation(X_next[:3, :3]) - thetau_from_rotation(R_DC)) / dt
        np.testing.assert_allclose(dp, -lam * p_DC, atol=1e-5)
        np.testing.assert_allclose(dtu, -lam * thetau_from_rotation(R_DC), atol=1e-5)
        T_c_wrong = pbvs_law(R_DC, p_DC / d_star, 1.3 * d_star, lam)
        np.testing.assert_allclose(T_c_wrong[:3], 1.3 * T_c[:3], rtol=1e-12)
        np.testing.assert_allclose(T_c_wrong[3:], T_c[3:], rtol=1e-12)


def test_continuous_motion_is_exponential_on_a_straight_line():
    """Integrated with a fine step, the camera reaches D exponentially, its centre on the
    segment to D's origin (the bend is first order in the step, bound theta lambda dt/4)."""
    rng = np.random.default_rng(1)
    lam, d_star, dt, steps = 1.5, 0.5, 2e-3, 1000
    R_DC, p_DC = _random_pose(rng)
    theta0, p0 = np.linalg.norm(thetau_from_rotation(R_DC)), p_DC.copy()
    X = make_pose(R_DC, p_DC)
    lateral, ratios = [], []
    for _ in range(steps):
        X = X @ twist_displacement(pbvs_law(X[:3, :3], X[:3, 3] / d_star, d_star, lam), dt)
        p = X[:3, 3]
        lateral.append(np.linalg.norm(p - (p @ p0) / (p0 @ p0) * p0))
        ratios.append((np.linalg.norm(p) / np.linalg.norm(p0),
                       np.linalg.norm(thetau_from_rotation(X[:3, :3])) / theta0))
    t = dt * np.arange(1, steps + 1)
    ratios = np.array(ratios)
    np.testing.assert_allclose(ratios[:, 0], np.exp(-lam * t), atol=2e-3)
    # The rotation keeps its axis: theta_k = theta_0 (1 - lambda dt)^k exactly.
    np.testing.assert_allclose(ratios[:, 1], (1 - lam * dt) ** np.arange(1, steps + 1),
                               rtol=1e-9)
    assert max(lateral) < theta0 * lam * dt / 4 * np.linalg.norm(p0)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="R_DC"):
        pbvs_law(2 * np.eye(3), np.zeros(3), 0.5, 1.0)
    with pytest.raises(ValueError, match="t must have shape"):
        pbvs_law(np.eye(3), np.zeros(2), 0.5, 1.0)
    with pytest.raises(ValueError, match="d_star_est_m"):
        pbvs_law(np.eye(3), np.zeros(3), -0.5, 1.0)
    with pytest.raises(ValueError, match="lambda_per_s"):
        pbvs_law(np.eye(3), np.zeros(3), 0.5, 0.0)


def test_from_images_recovers_the_true_pose(paper):
    K = paper.camera.intrinsics().K
    s_star, s = paper.desired_image(), paper.initial_image()
    X_DC, d_star = paper.X_DC_initial(), paper.d_star_m()
    lam = paper.control.lambda_per_s
    T_c, recon = pbvs_from_images(s, s_star, K, paper.reference_indices(), d_star, lam)
    assert recon.rms_reprojection_px < 1e-6
    # P1's marks are coplanar to 0.04 mm only (paper.yaml): t is exact to ~1e-7.
    np.testing.assert_allclose(T_c, pbvs_law(X_DC[:3, :3], X_DC[:3, 3] / d_star, d_star, lam),
                               rtol=1e-6)
    # At the goal t = 0: the default normal prior keeps the pure rotation from failing.
    T_c_goal, _ = pbvs_from_images(s_star, s_star, K, paper.reference_indices(), d_star, lam)
    np.testing.assert_allclose(T_c_goal, 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="pure rotation"):
        pbvs_from_images(s_star, s_star, K, paper.reference_indices(), d_star, lam,
                         n_star_prior=None)


def test_ideal_loop_converges_exponentially_on_a_straight_line(moderate):
    run = run_ideal(moderate, "pbvs")
    assert run.status == "converged", run.message
    assert not run.log["hidden"].any() and run.log["border_margin_px"].min() > 0
    lam, T = moderate.control.lambda_per_s, moderate.camera.period_s
    X_DT = invert_pose(moderate.X_TD())
    p_DC = run.log["p_TC"] @ X_DT[:3, :3].T + X_DT[:3, 3]
    k = np.arange(len(p_DC))
    # The held twist turns about the fixed axis u: theta decays as (1 - lambda T)^k exactly
    # (the reconstruction is exact on ideal images); |p_DC| follows within 1 % of |p_0|.
    decay = (1 - lam * T) ** k
    p0 = p_DC[0]
    np.testing.assert_allclose(np.linalg.norm(p_DC, axis=1) / np.linalg.norm(p0), decay,
                               atol=0.01)
    lateral = np.linalg.norm(p_DC - np.outer(p_DC @ p0 / (p0 @ p0), p0), axis=1)
    theta0 = np.linalg.norm(MODERATE_TU)
    assert lateral.max() < theta0 * lam * T / 4 * np.linalg.norm(p0)  # measured 0.5 % of |p0|
    assert np.linalg.norm(p_DC[-1]) < 1e-3


def test_ideal_loop_on_paper_leaves_the_image(paper):
    """PBVS turns and translates on a straight line, blind to the image: from the paper's
    pose mark 6 leaves the image within a few frames (measured: t = 0.04 s at 10 1/s)."""
    run = run_ideal(paper, "pbvs")
    assert run.status == "fov_exit", run.message
    import re

    marks = re.search(r"marks \[([0-9, ]+)\] left the image", run.message).group(1)
    assert "6" in marks.split(", ") and run.log["t_s"][-1] < 0.2
    np.testing.assert_array_equal(run.log["T_c"][-1], 0.0)


def _failing_after(frames):
    calls = []
    real = pbvs_from_images

    def fake(*args, **kwargs):
        calls.append(1)
        if len(calls) > frames:
            raise ValueError("marks [3] are reconstructed behind a camera")
        return real(*args, **kwargs)
    return fake


def test_reconstruction_failure_stops_the_ideal_loop(moderate, monkeypatch):
    monkeypatch.setattr(builtin_laws, "pbvs_from_images", _failing_after(3))
    run = run_ideal(moderate, "pbvs")
    assert run.status == "reconstruction_failed"
    assert "behind a camera" in run.message and run.message.startswith("t = 0.12 s")
    np.testing.assert_array_equal(run.log["T_c"][-1], 0.0)  # safe stop
    assert len(run.log["t_s"]) == 4


def test_drake_pbvs_converges_and_reports_reconstruction_failure(moderate, monkeypatch):
    from ivs_drake.drake.run import run_drake

    run = run_drake(moderate, mode="ideal", controller="pbvs")
    assert run.status == "converged", run.message
    X_DT = invert_pose(moderate.X_TD())
    assert np.linalg.norm(X_DT[:3, :3] @ run.log["p_TC"][-1] + X_DT[:3, 3]) < 2e-3
    monkeypatch.setattr(builtin_laws, "pbvs_from_images", _failing_after(3))  # one law, both loops
    failed = run_drake(moderate, mode="ideal", controller="pbvs")
    assert failed.status == "reconstruction_failed", failed.message
    assert "behind a camera" in failed.message
    np.testing.assert_array_equal(failed.log["qdot"][-1], 0.0)
