"""predict_image, M_matrix and image_jacobian_Y against true projections and finite differences."""

import numpy as np
import pytest
from synthetic import K_SKEW, K_SQUARE, paper_scene, random_scene

from ivs_drake.core.interaction import interaction_matrix_rho
from ivs_drake.core.prediction import (
    M_matrix,
    Y_of,
    image_jacobian_Y,
    image_jacobian_Y_unchecked,
    predict_image,
    predict_unchecked,
    prediction_m_star,
)
from ivs_drake.core.reconstruction import reconstruct
from ivs_drake.core.rotation import L_w, rotation_from_thetau, thetau_from_rotation


def _scenes(seed, count):
    rng = np.random.default_rng(seed)
    scenes = [paper_scene()]
    for i in range(count - 1):
        n_plane, n_off = ((4, 7), (3, 6))[i % 2]
        scenes.append(random_scene(rng, K_SKEW if i % 3 else K_SQUARE, n_plane, n_off))
    return rng, scenes


def _random_Y(rng):
    return np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.5, 0.5, 3)])


def test_initial_and_desired_images():
    _, scenes = _scenes(20, 40)
    for scene in scenes:
        recon = reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx, refine=False)
        Y_i = Y_of(recon)
        assert np.allclose(Y_i, np.concatenate([scene.t, thetau_from_rotation(scene.R_DC)]))
        uv, rho = predict_image(Y_i, recon, scene.K)
        true_uv, true_rho = scene.image_at(scene.R_DC, scene.p_DC)
        assert np.max(np.abs(uv - true_uv)) < 1e-8
        assert np.max(np.abs(rho - true_rho)) < 1e-9
        uv, rho = predict_image(np.zeros(6), recon, scene.K)
        assert np.max(np.abs(uv - scene.uv_star)) < 1e-8
        assert np.max(np.abs(rho - scene.rho_star)) < 1e-9


def test_random_poses_match_true_projection():
    """At any Y the prediction is the projection of the true marks from X_DC(Y), d* known."""
    rng, scenes = _scenes(21, 30)
    checked = 0
    for scene in scenes:
        recon = reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx, refine=False)
        m_star_h = prediction_m_star(recon, scene.K)
        for _ in range(10):
            Y = _random_Y(rng)
            R_DC = rotation_from_thetau(Y[3:])
            true_uv, true_rho = scene.image_at(R_DC, scene.d_star * Y[:3])
            if np.any(true_rho <= 0.05):
                continue
            uv, rho = predict_image(Y, recon, scene.K)
            assert np.max(np.abs(uv - true_uv)) < 1e-7
            assert np.max(np.abs(rho - true_rho)) < 1e-9
            fast = predict_unchecked(Y, m_star_h, recon.n_star, recon.kappa, recon.rho_star, scene.K)
            assert np.array_equal(fast[0], uv) and np.array_equal(fast[1], rho)
            checked += 1
    assert checked > 200


def test_behind_the_camera_raises():
    scene = paper_scene()
    recon = reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx)
    Y = np.array([0.0, 0.0, 1.2 * recon.rho_star.min(), 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"Y puts marks \[.*\] behind the camera"):
        predict_image(Y, recon, scene.K)
    with pytest.raises(ValueError, match=r"Y must have shape \(6\)"):
        predict_image(np.zeros(5), recon, scene.K)
    with pytest.raises(ValueError, match="Y contains NaN"):
        predict_image(np.full(6, np.nan), recon, scene.K)
    with pytest.raises(ValueError, match="K is singular"):
        predict_image(np.zeros(6), recon, np.diag([0.0, 800.0, 1.0]))


def _central_difference(f, x, h):
    columns = []
    for k in range(x.size):
        dx = np.zeros_like(x)
        dx[k] = h
        columns.append((f(x + dx) - f(x - dx)) / (2 * h))
    return np.column_stack(columns)


def test_image_jacobian_matches_finite_differences_and_not_d_star():
    rng, scenes = _scenes(22, 20)
    for scene in scenes:
        recon = reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx, refine=False)
        for Y in (Y_of(recon), np.zeros(6), _random_Y(rng)):
            uv, rho = predict_image(Y, recon, scene.K)
            J = image_jacobian_Y(uv, rho, Y, scene.K)
            def uv_at(y, recon=recon, K=scene.K):
                return predict_image(y, recon, K)[0].ravel()

            J_fd = _central_difference(uv_at, Y, 1e-6)
            assert np.max(np.abs(J - J_fd)) < 1e-6 * np.max(np.abs(J))
            assert np.allclose(image_jacobian_Y_unchecked(uv, rho, Y, scene.K), J, rtol=0,
                               atol=1e-9)
            for d_star in (0.05, 0.7, 3.0):
                J_d = interaction_matrix_rho(uv, rho, d_star, scene.K) @ M_matrix(Y, d_star)
                assert np.allclose(J_d, J, rtol=0, atol=1e-9 * np.max(np.abs(J)))


def test_M_matrix_maps_dY_dt_to_the_camera_twist():
    """Camera moving with twist [v; w] in C: dp_DC/dt = R_DC v, dR_DC/dt = R_DC [w]_x."""
    rng = np.random.default_rng(23)
    for i in range(100):
        thetau = rng.normal(size=3)
        thetau *= rng.uniform(0.0, 3.0) / np.linalg.norm(thetau)
        if i == 0:
            thetau = np.zeros(3)
        R0, p0 = rotation_from_thetau(thetau), rng.normal(size=3)
        v, w, d_star = rng.normal(size=3), rng.normal(size=3), rng.uniform(0.2, 2.0)

        def Y_at(s, R0=R0, p0=p0, v=v, w=w, d_star=d_star):
            R = R0 @ rotation_from_thetau(s[0] * w)
            return np.concatenate([(p0 + s[0] * R0 @ v) / d_star, thetau_from_rotation(R)])

        dY_dt = _central_difference(Y_at, np.zeros(1), 1e-6).ravel()
        M = M_matrix(np.concatenate([p0 / d_star, thetau]), d_star)
        assert np.allclose(M @ dY_dt, np.concatenate([v, w]), atol=1e-7)
        assert np.allclose(np.linalg.inv(M[3:, 3:]), L_w(thetau), atol=1e-10)


def test_M_matrix_bad_input():
    with pytest.raises(ValueError, match="d_star must be finite and > 0"):
        M_matrix(np.zeros(6), 0.0)
    with pytest.raises(ValueError, match="d_star must be finite and > 0"):
        M_matrix(np.zeros(6), np.nan)
    with pytest.raises(ValueError, match=r"Y must have shape \(6\)"):
        M_matrix(np.zeros(3), 1.0)
