"""core.reconstruction.check_reconstruction: a reconstruction the images
do not support is refused, with its figure. Ground truth: the paper's marks projected at
known poses (Scenario.project_marks), the true rho* = Z*_j / d* from the geometry, and
Monte-Carlo noise draws."""

import itertools

import numpy as np
import pytest

from ivs_drake.core.pose import make_pose
from ivs_drake.core.reconstruction import (
    check_reconstruction,
    reconstruct,
    reconstruction_quality,
)
from ivs_drake.core.rotation import rotation_from_thetau
from ivs_drake.scenario import with_overrides
from ivs_drake.servo.planning import plan_task


@pytest.fixture(scope="module")
def setup(paper):
    K = paper.camera.intrinsics().K
    true_rho = ((paper.p_TM() - paper.X_TD()[:3, 3]) @ paper.X_TD()[:3, :3])[:, 2] \
        / paper.d_star_m()
    return K, paper.reference_indices(), true_rho


def _turned(paper, translation_m, thetau=(0.0, 0.0, 0.2), direction=(1.0, 0.5, 0.2)):
    """The marks seen from the desired camera turned by thetau and moved by translation_m."""
    direction = np.asarray(direction) / np.linalg.norm(direction)
    X_DC = make_pose(rotation_from_thetau(thetau), translation_m * direction)
    return paper.project_marks(paper.X_TD() @ X_DC)


def test_the_paper_images_pass_with_their_figures(paper, setup):
    K, plane, true_rho = setup
    recon = reconstruct(paper.desired_image(), paper.initial_image(), K, plane_idx=plane)
    quality = check_reconstruction(recon, K, **paper.reconstruction_check())
    assert quality.sigma_px == pytest.approx(0.3)  # vision.centroid_sigma_px, no noise
    assert quality.rms_reprojection_px < 1e-9 < quality.max_rms_px
    assert quality.rho_star_error.max() < 0.01
    np.testing.assert_allclose(recon.rho_star, true_rho, rtol=1e-6)


def test_predicted_rho_star_error_matches_monte_carlo(paper, setup):
    """The linearized standard deviation of rho* at 0.5 px equals the spread of 150 noisy
    reconstructions of the paper's images (per mark, within 25 %)."""
    K, plane, true_rho = setup
    rng = np.random.default_rng(3)
    us, ui = paper.desired_image(), paper.initial_image()
    recon = reconstruct(us, ui, K, plane_idx=plane)
    predicted = reconstruction_quality(recon, K, 0.5).rho_star_error
    relative = [reconstruct(us + rng.normal(scale=0.5, size=us.shape),
                            ui + rng.normal(scale=0.5, size=ui.shape), K,
                            plane_idx=plane).rho_star / true_rho - 1 for _ in range(150)]
    np.testing.assert_allclose(np.std(relative, axis=0), predicted, rtol=0.25)


def test_swapped_marks_are_refused(paper, setup):
    """Two marks swapped in the initial image (55 pairs): reconstruct accepts some of them
    (20 today, 1.15-36 px RMS); the check refuses every one, naming the reprojection error
    or the conditioning -- with no noise and with 0.5 px of noise assumed."""
    K, plane, _ = setup
    us, ui = paper.desired_image(), paper.initial_image()
    passed = []
    for i, j in itertools.combinations(range(len(ui)), 2):
        swapped = ui.copy()
        swapped[[i, j]] = swapped[[j, i]]
        try:
            passed.append(reconstruct(us, swapped, K, plane_idx=plane))
        except ValueError:
            continue
    assert len(passed) >= 10  # reconstruct alone lets many through
    for noise in (0.0, 0.5):
        limits = with_overrides(paper, noise_px=noise).reconstruction_check()
        for recon in passed:
            with pytest.raises(ValueError, match="reprojection error .* px RMS exceeds|"
                               "badly conditioned"):
                check_reconstruction(recon, K, **limits)


@pytest.mark.parametrize("swap", [(6, 9), (1, 3), (7, 10)], ids=["7-10", "2-4", "8-11"])
def test_plan_task_refuses_a_swapped_initial_image(paper, setup, swap):
    """Marks 7 and 10 (1 px RMS of reprojection, the subtlest swap), 2 and 4, 8 and 11 swapped
    in the initial image: reconstruct accepts the images, plan_task's check refuses them
    (status reconstruction_failed, no reconstruction, no plan), naming the reprojection
    error; the true initial image still plans."""
    K, plane, _ = setup
    us, ui = paper.desired_image(), paper.initial_image()
    swapped = ui.copy()
    swapped[list(swap)] = swapped[list(swap[::-1])]
    reconstruct(us, swapped, K, plane_idx=plane)  # no error: the check is what refuses
    task = plan_task(paper, us, swapped, method="potential-field")
    assert task.plan.status == "reconstruction_failed", task.plan.message
    assert "reprojection error" in task.plan.message
    assert task.recon is None and task.trajectory is None and not task.plan.ok
    assert plan_task(paper, us, ui, method="potential-field").plan.ok


def test_noisy_correct_images_are_rarely_refused(paper, setup):
    """With the noise the check assumes, a correct reconstruction passes (the reprojection
    bound is the 99.9 % chi-square quantile): at most 2 refusals in 200 noisy draws."""
    K, plane, _ = setup
    rng = np.random.default_rng(4)
    limits = with_overrides(paper, noise_px=0.5).reconstruction_check()
    us, ui = paper.desired_image(), paper.initial_image()
    refused = 0
    for _ in range(200):
        recon = reconstruct(us + rng.normal(scale=0.5, size=us.shape),
                            ui + rng.normal(scale=0.5, size=ui.shape), K, plane_idx=plane)
        try:
            check_reconstruction(recon, K, **limits)
        except ValueError:
            refused += 1
    assert refused <= 2


def test_near_pure_rotations_with_noise_are_refused_when_rho_star_is_far_off(paper, setup):
    """A rotation of 0.2 rad with 3 to 10 mm of translation (|t| = 0.006-0.02 d*) and 0.5 px
    of noise: every reconstruction whose rho* is more than 50 % off the truth (the
    geometry's) is refused as badly conditioned (or by reconstruct itself); the figure is
    in the message."""
    K, plane, true_rho = setup
    rng = np.random.default_rng(5)
    limits = with_overrides(paper, noise_px=0.5).reconstruction_check()
    us = paper.desired_image()
    far_off = refused = 0
    for translation in np.linspace(0.003, 0.01, 24):
        ui = _turned(paper, translation, direction=rng.normal(size=3))
        try:
            recon = reconstruct(us + rng.normal(scale=0.5, size=us.shape),
                                ui + rng.normal(scale=0.5, size=ui.shape), K, plane_idx=plane)
        except ValueError:
            continue
        error = np.abs(recon.rho_star / true_rho - 1).max()
        try:
            check_reconstruction(recon, K, **limits)
        except ValueError as refusal:
            refused += 1
            assert "px RMS exceeds" in str(refusal) or " %" in str(refusal) \
                or "undetermined" in str(refusal)
        else:
            assert error <= 0.5, f"{1000 * translation:.1f} mm: rho* {100 * error:.0f} % off"
        far_off += error > 0.5
    assert far_off >= 3 and refused >= far_off  # the sample has such cases, all refused
    # Well away from a pure rotation (10 cm), the same noise passes.
    ui = _turned(paper, 0.1)
    for _ in range(10):
        recon = reconstruct(us + rng.normal(scale=0.5, size=us.shape),
                            ui + rng.normal(scale=0.5, size=ui.shape), K, plane_idx=plane)
        check_reconstruction(recon, K, **limits)


def test_bad_arguments(paper, setup):
    K, plane, _ = setup
    recon = reconstruct(paper.desired_image(), paper.initial_image(), K, plane_idx=plane)
    with pytest.raises(ValueError, match="sigma_px"):
        check_reconstruction(recon, K, sigma_px=0.0, max_rho_star_error=0.25)
    with pytest.raises(ValueError, match="max_rho_star_error"):
        check_reconstruction(recon, K, sigma_px=0.3, max_rho_star_error=float("nan"))
