"""reconstruct against the true pose, plane and depths of synthetic scenes (docs/method.md sec. 4)."""

import dataclasses

import numpy as np
import pytest
from synthetic import K_SKEW, K_SQUARE, paper_scene, random_scene, rotation_angle_deg

from ivs_drake.core import bundle_adjustment, reconstruction
from ivs_drake.core.bundle_adjustment import bundle, model_residuals
from ivs_drake.core.planar_choice import AmbiguousReconstruction
from ivs_drake.core.prediction import Y_of, predict_image
from ivs_drake.core.reconstruction import (
    Reconstruction,
    at_rest,
    chi2_quantile,
    reconstruct,
)
from ivs_drake.core.rotation import rotation_from_thetau


def _assert_recovers(recon, scene, tol=1e-9):
    assert np.max(np.abs(recon.R_DC - scene.R_DC)) < tol
    assert np.max(np.abs(recon.t - scene.t)) < tol
    assert np.max(np.abs(recon.n_star - scene.n_star)) < tol
    assert np.max(np.abs(recon.kappa - scene.kappa)) < tol
    assert np.max(np.abs(recon.rho_star - scene.rho_star)) < tol
    assert np.max(np.abs(recon.G - scene.G)) < tol * np.max(np.abs(scene.G))
    assert np.max(np.abs(recon.uv_star - scene.uv_star)) < 1e-6
    assert recon.rms_reprojection_px < 1e-6


@pytest.mark.parametrize("refine", [False, True], ids=["eq16", "refined"])
@pytest.mark.parametrize("n_plane, n_off", [(4, 7), (3, 5), (3, 8)])
def test_exact_random_scenes(refine, n_plane, n_off):
    rng = np.random.default_rng(10 * n_plane + n_off)
    for i in range(12 if refine else 30):
        K = K_SKEW if i % 2 else K_SQUARE
        scene = random_scene(rng, K, n_plane=n_plane, n_off=n_off)
        recon = reconstruct(scene.uv_star, scene.uv, K, scene.plane_idx, refine=refine)
        _assert_recovers(recon, scene)
        assert np.all(recon.kappa[scene.plane_idx] == 0.0)
        assert np.all(recon.plane_idx == scene.plane_idx)


def _displacement(R_DC, p_DC):
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R_DC, p_DC
    return X


def _perturbed(rng, R_DC, p_DC, angle_rad):
    """A measured displacement: the true one turned by angle_rad about a random axis, and
    its translation turned by as much (the arm's kinematics and mount error)."""
    axis = rng.normal(size=3)
    dR = rotation_from_thetau(angle_rad * axis / np.linalg.norm(axis))
    axis = rng.normal(size=3)
    dp = rotation_from_thetau(angle_rad * axis / np.linalg.norm(axis))
    return _displacement(R_DC @ dR, 1.7 * dp @ p_DC)  # any scale: the arm knows metres


def test_planar_choice_by_the_arm_recovers_the_true_motion():
    """Coplanar marks: the measured displacement, a few degrees off, picks the true
    decomposition in every scene; the other decomposition's motion picks the other one."""
    rng = np.random.default_rng(23)
    counts = {}
    for i in range(40):
        K = K_SKEW if i % 2 else K_SQUARE
        scene = random_scene(rng, K, n_plane=4 + i % 6, n_off=0)
        prior = _perturbed(rng, scene.R_DC, scene.p_DC, np.radians(2.0))
        recon = reconstruct(scene.uv_star, scene.uv, K, X_DC_prior=prior,
                            prior_margin_rad=np.radians(5.0))
        _assert_recovers(recon, scene)
        counts[recon.chosen_by] = counts.get(recon.chosen_by, 0) + 1
    assert counts.get("arm", 0) >= 20, counts  # the images alone rarely decide
    assert set(counts) <= {"arm", "images", "unique", "either"}


def test_planar_choice_false_prior_and_ambiguity():
    """A prior at the other decomposition's motion chooses it; a prior equally far from
    both is refused as ambiguous, naming the scenario field that fixes it."""
    rng = np.random.default_rng(5)
    tested = 0
    while tested < 10:
        scene = random_scene(rng, K_SQUARE, n_plane=5, n_off=0)
        try:
            reconstruct(scene.uv_star, scene.uv, K_SQUARE)
        except AmbiguousReconstruction:
            pass
        else:
            continue  # the images decided alone
        true = _displacement(scene.R_DC, scene.p_DC)
        recon = reconstruct(scene.uv_star, scene.uv, K_SQUARE, X_DC_prior=true,
                            prior_margin_rad=np.radians(5.0))
        other = [c for c in reconstruction._decompositions(
            np.linalg.solve(K_SQUARE, recon.G @ K_SQUARE),
            np.column_stack([(scene.uv_star - K_SQUARE[:2, 2]) / 800.0, np.ones(5)]),
            np.arange(5), 1e-9) if not np.allclose(c[0], scene.R_DC, atol=1e-6)]
        assert len(other) == 1
        R_f, t_f, n_f = other[0]
        chosen = reconstruct(scene.uv_star, scene.uv, K_SQUARE,
                             X_DC_prior=_displacement(R_f, t_f), prior_margin_rad=1e-3)
        assert chosen.chosen_by == "arm"
        assert np.allclose(chosen.R_DC, R_f, atol=1e-9) and np.allclose(chosen.n_star, n_f)
        # a normal prior halfway between both normals, and no arm: ambiguous
        halfway = scene.n_star + n_f
        with pytest.raises(AmbiguousReconstruction, match="reconstruction.n_star_prior"):
            reconstruct(scene.uv_star, scene.uv, K_SQUARE, n_star_prior=halfway,
                        prior_margin_rad=np.radians(5.0))
        # a rough normal decides without the arm
        recon = reconstruct(scene.uv_star, scene.uv, K_SQUARE,
                            n_star_prior=scene.n_star + rng.normal(scale=0.05, size=3),
                            prior_margin_rad=np.radians(5.0))
        assert recon.chosen_by == "normal prior"
        _assert_recovers(recon, scene)
        tested += 1


def test_at_rest_places_every_mark_at_d_star():
    scene = paper_scene()
    recon = at_rest(scene.uv_star, scene.uv_star, scene.K, [0, 1, 2, 3])
    assert recon.chosen_by == "at rest" and recon.rms_reprojection_px == 0.0
    assert np.allclose(recon.R_DC, np.eye(3)) and np.all(recon.t == 0)
    assert np.allclose(recon.rho_star, 1.0)
    assert np.allclose(Y_of(recon), 0.0)


@pytest.mark.parametrize("plane_idx", [[0, 1, 2, 3], [0, 1, 2], [3, 1, 0]])
def test_exact_paper_case(plane_idx):
    scene = paper_scene()
    recon = reconstruct(scene.uv_star, scene.uv, scene.K, plane_idx)
    _assert_recovers(recon, scene)
    assert isinstance(recon, Reconstruction)
    with pytest.raises(dataclasses.FrozenInstanceError):
        recon.t = np.zeros(3)


def test_coplanar_scenes_ambiguous_unless_prior():
    rng = np.random.default_rng(11)
    raised = 0
    for _ in range(30):
        scene = random_scene(rng, K_SQUARE, n_plane=6, n_off=0)
        try:
            recon = reconstruct(scene.uv_star, scene.uv, K_SQUARE)
        except ValueError as error:
            assert isinstance(error, AmbiguousReconstruction)
            assert "coplanar" in str(error) and "reconstruction.n_star_prior" in str(error)
            raised += 1
        else:  # only one decomposition had positive depths: it must be the true one
            _assert_recovers(recon, scene)
        prior = scene.n_star + rng.normal(scale=0.1, size=3)
        recon = reconstruct(scene.uv_star, scene.uv, K_SQUARE, n_star_prior=prior)
        _assert_recovers(recon, scene)
    assert raised >= 15
    scene = paper_scene()
    with pytest.raises(AmbiguousReconstruction, match="no prior given"):
        reconstruct(scene.uv_star[:4], scene.uv[:4], scene.K)


def test_pure_rotation():
    scene = paper_scene()
    scene = dataclasses.replace(scene, R_DC=rotation_from_thetau([0.05, -0.04, 0.3]),
                                p_DC=np.zeros(3))
    with pytest.raises(ValueError, match="pure rotation"):
        reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx)
    prior = np.array([0.0, 0.0, 2.0])
    recon = reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx, n_star_prior=prior)
    assert np.max(np.abs(recon.R_DC - scene.R_DC)) < 1e-9
    assert np.all(recon.t == 0.0) and np.all(recon.kappa == 0.0)
    assert np.allclose(recon.n_star, [0.0, 0.0, 1.0])
    m_star = np.linalg.solve(scene.K, np.column_stack([scene.uv_star, np.ones(11)]).T).T
    assert np.allclose(recon.rho_star, 1.0 / m_star[:, 2])
    uv, _ = predict_image(Y_of(recon), recon, scene.K)  # rotation alone: depths do not matter
    assert np.max(np.abs(uv - scene.uv)) < 1e-9


def test_noisy_marks_with_and_without_refinement():
    """0.5 px noise on 11 marks (4 on the plane): the figures of docs/method.md sec. 9.2."""
    rng = np.random.default_rng(12)
    figures = {False: ([], []), True: ([], [])}
    failures = {False: 0, True: 0}
    for i in range(60):
        scene = paper_scene() if i % 6 == 0 else random_scene(rng, K_SKEW if i % 2 else K_SQUARE)
        uv_star = scene.uv_star + rng.normal(scale=0.5, size=scene.uv_star.shape)
        uv = scene.uv + rng.normal(scale=0.5, size=scene.uv.shape)
        for refine in (False, True):
            try:
                recon = reconstruct(uv_star, uv, scene.K, scene.plane_idx, refine=refine)
            except ValueError as error:
                assert "behind a camera" in str(error)
                failures[refine] += 1
                continue
            predicted, _ = predict_image(Y_of(recon), recon, scene.K)
            figures[refine][0].append(rotation_angle_deg(recon.R_DC, scene.R_DC))
            figures[refine][1].append(np.median(np.linalg.norm(predicted - uv, axis=1)))
    rotation_deg, image_px = (np.median(f) for f in figures[True])
    print(f"refined: rotation {rotation_deg:.3f} deg, image {image_px:.3f} px (median); "
          f"eq. 16 only: {np.median(figures[False][0]):.3f} deg, "
          f"{np.median(figures[False][1]):.3f} px; failures {failures}")
    assert failures[True] == 0
    assert rotation_deg <= 1.0
    assert image_px <= 2.0
    assert np.median(figures[False][0]) > rotation_deg  # the refinement helps


def test_exact_images_refine_one_decomposition(monkeypatch):
    """Noiseless images: the decomposition that reproduces them exactly is refined alone
    (and recovers the truth); with 0.5 px of noise every decomposition is refined, and
    the winner is the one with the smallest refined error."""
    calls = []
    refine = bundle_adjustment.refine
    monkeypatch.setattr(bundle_adjustment, "refine",
                        lambda model, *args: calls.append(model) or refine(model, *args))
    rng = np.random.default_rng(14)
    two_solutions = 0
    for i in range(12):
        scene = random_scene(rng, K_SKEW if i % 2 else K_SQUARE)
        H = np.linalg.solve(scene.K, scene.G @ scene.K)
        m_star = np.column_stack([scene.uv_star, np.ones(len(scene.uv))]) @ np.linalg.inv(
            scene.K).T
        candidates = len(reconstruction._decompositions(H, m_star, scene.plane_idx, 1e-9))
        two_solutions += candidates == 2
        calls.clear()
        _assert_recovers(reconstruct(scene.uv_star, scene.uv, scene.K, scene.plane_idx), scene)
        assert len(calls) == 1
        noisy = scene.uv + rng.normal(scale=0.5, size=scene.uv.shape)
        calls.clear()
        recon = reconstruct(scene.uv_star, noisy, scene.K, scene.plane_idx)
        assert len(calls) == candidates
        assert recon.rms_reprojection_px > bundle_adjustment.EXACT_RMS_PX
        assert rotation_angle_deg(recon.R_DC, scene.R_DC) < 5.0
    assert two_solutions >= 6  # the case that matters: a second decomposition to skip


def test_refinement_jacobian_matches_finite_differences():
    """The bundle adjustment's analytic Jacobian against central differences of its
    residuals, at points away from the start. unpack keeps its last model for the
    Jacobian (the solver asks for the residuals, then the Jacobian, at the same x): that
    model must not change when the solver then writes over the buffer it passed."""
    rng = np.random.default_rng(13)
    for i in range(6):
        K = K_SKEW if i % 2 else K_SQUARE
        scene = random_scene(rng, K)
        off = np.setdiff1d(np.arange(len(scene.uv)), scene.plane_idx)
        m_star = np.column_stack([scene.uv_star, np.ones(len(scene.uv))]) @ np.linalg.inv(K).T
        model0 = (scene.R_DC, scene.t, scene.n_star, scene.kappa, m_star)
        x0, unpack, jacobian = bundle(model0, off, K)
        x = x0 + rng.normal(scale=1e-2, size=x0.size)

        def residuals(x, unpack=unpack, scene=scene, K=K):
            return model_residuals(unpack(x), scene.uv_star, scene.uv, K)

        residuals(x)  # the cache now holds x's model
        analytic = jacobian(x)
        h = 1e-6
        numeric = np.column_stack([(residuals(x + h * e) - residuals(x - h * e)) / (2 * h)
                                   for e in np.eye(x.size)])
        assert np.max(np.abs(analytic - numeric)) < 1e-4 * max(1.0, np.max(np.abs(numeric)))
        buffer = x.copy()
        residuals(buffer)
        buffer[:] = rng.normal(size=x.size)  # the solver reuses its buffer as scratch
        assert np.array_equal(jacobian(x.copy()), analytic)


def test_bad_input():
    scene = paper_scene()
    with pytest.raises(ValueError, match=r"n_star_prior must have shape \(3\)"):
        reconstruct(scene.uv_star, scene.uv, scene.K, n_star_prior=[0.0, 1.0])
    with pytest.raises(ValueError, match="n_star_prior must be a nonzero vector"):
        reconstruct(scene.uv_star, scene.uv, scene.K, n_star_prior=np.zeros(3))
    with pytest.raises(ValueError, match="uv contains NaN"):
        reconstruct(scene.uv_star, np.full((11, 2), np.nan), scene.K, scene.plane_idx)
    with pytest.raises(ValueError, match="same number of points"):
        reconstruct(scene.uv_star, scene.uv[:9], scene.K, scene.plane_idx)
    with pytest.raises(ValueError, match="K is singular"):
        reconstruct(scene.uv_star, scene.uv, np.diag([800.0, 0.0, 1.0]), scene.plane_idx)


@pytest.mark.parametrize("dof", [1, 2, 3, 7, 13])
@pytest.mark.parametrize("q", [0.5, 0.99, 0.999])
def test_chi2_quantile_inverts_the_chi2_cdf(dof, q):
    """Ground truth: the chi-square CDF integrated numerically from its density."""
    from math import gamma

    x = chi2_quantile(q, dof)
    t = np.linspace(0.0, x, 200001)[1:]
    density = t ** (dof / 2 - 1) * np.exp(-t / 2) / (2 ** (dof / 2) * gamma(dof / 2))
    # the density is integrable at 0 for dof = 1: add the part below t[0] analytically
    head = (t[0] / 2) ** (dof / 2) / gamma(dof / 2 + 1)
    cdf = head + np.trapezoid(density, t)
    assert abs(cdf - q) < 2e-4
