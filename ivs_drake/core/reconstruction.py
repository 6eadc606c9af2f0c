"""Scaled Euclidean reconstruction from the desired and current images (paper sec. 3.1).

From the homography G of the reference plane Pi (eqs. 9, 11), H = A^-1 G A is decomposed
as H = R_DC^T - R_DC^T t n*^T (eq. 12, t = p_DC / d*). The marks off Pi pick the right one
of the two decompositions with positive depths (their epipolar lines meet at the epipole
e ~ A R_DC^T t), and give k_j = d_j / Z*_j (eq. 16) and rho*_j = Z*_j / d* =
1 / (n*^T m*_j - k_j) (docs/method.md sec. 4). A bundle adjustment in the scaled space then
refines everything on the pixel reprojection error of eq. 15 in both images (sec. 9.2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.special import gammaincinv

from ._checks import as_finite_array, check_positive_scalar
from .bundle_adjustment import best_refined, bundle, model_depths, model_residuals
from .camera import check_intrinsic_matrix, homogeneous, pixels_to_normalized
from .decomposition import decompose_homography
from .homography import estimate_homography
from .planar_choice import choose_planar


@dataclass(frozen=True)
class Reconstruction:
    """A scaled Euclidean reconstruction of n marks (eqs. 12, 15, 16).

    Attributes:
        R_DC: (3, 3) rotation of the current camera C in the desired camera D.
        t: (3,) p_DC / d*, the scaled position of C in D.
        n_star: (3,) unit normal of Pi in D, with n*^T X_D = d* > 0 on Pi.
        kappa: (n,) k_j = d_j / Z*_j (0 on Pi).
        rho_star: (n,) Z*_j / d*.
        G: (3, 3) projective homography of Pi, p ~ G p* (scaled as estimate_homography's).
        uv_star: (n, 2) the model's desired image (the refined estimate of the measured
            desired marks when refined, the measured ones otherwise): the m* of eq. 15.
        plane_idx: (m,) indices of the marks on Pi.
        rms_reprojection_px: RMS pixel distance between the model's images (desired and
            current, eq. 15) and the measured ones, over the 2n image points.
        chosen_by: how the decomposition of H was chosen (:data:`.planar_choice.CHOSEN_BY`):
            "unique", "off-plane marks", or for coplanar marks "images", "arm", "normal
            prior", "either" (:func:`.planar_choice.choose_planar`); "at rest" for
            :func:`at_rest`.
    """

    R_DC: np.ndarray
    t: np.ndarray
    n_star: np.ndarray
    kappa: np.ndarray
    rho_star: np.ndarray
    G: np.ndarray
    uv_star: np.ndarray
    plane_idx: np.ndarray
    rms_reprojection_px: float
    chosen_by: str = "unique"


def reconstruct(uv_star, uv, K, plane_idx=None, n_star_prior=None, refine=True, *,
                X_DC_prior=None, prior_margin_rad: float = 0.0,
                min_translation: float = 1e-9, max_nfev: int = 100) -> Reconstruction:
    """Scaled Euclidean reconstruction from the desired image uv_star and the current uv.

    Args:
        uv_star, uv: (n, 2) pixel marks in the desired (D) and current (C) images.
        K: (3, 3) intrinsic matrix A.
        plane_idx: marks on the reference plane Pi (see :func:`estimate_homography`);
            ``None``: all marks on Pi.
        n_star_prior: (3,) rough normal of Pi in D; used only when the images cannot tell
            the two decompositions apart (all marks coplanar) or for a pure rotation.
        X_DC_prior: (4, 4) the camera displacement (C in D) the robot measures, e.g. by
            its forward kinematics; used only to choose between the two decompositions of
            a planar homography (:func:`.planar_choice.choose_planar`), before n_star_prior.
        prior_margin_rad: how much nearer to a prior (rad) the chosen planar decomposition
            must be (>= 0; 0: the nearer wins, a tie the first).
        refine: run a bundle adjustment in the scaled space (scipy least_squares, analytic
            Jacobian) over R_DC, t, n*, the k_j of the off-plane marks and the desired
            marks m*_j, on the pixel residuals of both images (eq. 15). Strongly advised
            with noisy images (docs/method.md sec. 9.2).
        min_translation: below this |t| (units of d*) the motion is a pure rotation.
        max_nfev: bound on the function evaluations of each refinement.

    Choice among the decompositions of H (eq. 12): those with the plane marks in front of
    both cameras are kept (usually two). With marks off Pi and refine=False, those whose
    k_j of eq. 16 also put every mark in front are preferred, then the epipole test: the
    lines m_j x H m*_j of the off-plane marks meet at e ~ R_DC^T t (eq. 15, normalized
    coordinates); keep the solution whose R_DC^T t is closest to all of them. With
    refine=True every kept solution is refined and the one with the smallest reprojection
    error wins (with 0.5 px of noise on 11 marks the epipole test alone chose wrong in 30
    of 185 two-solution trials, the refined error in none of 200); a solution that
    reproduces both images exactly (:data:`.bundle_adjustment.EXACT_RMS_PX`, noiseless
    images) wins without the others being refined. With all marks coplanar and two solutions,
    :func:`.planar_choice.choose_planar` decides (the depths and the plate's side, then
    X_DC_prior, then n_star_prior); when nothing decides, AmbiguousReconstruction (a
    ValueError) is raised.

    Pure rotation (|t| < min_translation): the images hold no depth information, so n*
    and rho* cannot be measured. Without n_star_prior a ValueError is raised; with it,
    R_DC is kept, t = 0, n* = n_star_prior, kappa = 0 and rho*_j = 1 / (n*^T m*_j) (every
    mark is placed on Pi), without refinement.

    Raises:
        ValueError: bad input (see estimate_homography), an ambiguous choice, a pure
        rotation without n_star_prior, or marks reconstructed behind a camera.
    """
    K = check_intrinsic_matrix(K)
    G = estimate_homography(uv_star, uv, K, plane_idx)
    uv_star, uv = np.asarray(uv_star, dtype=float), np.asarray(uv, dtype=float)
    n = uv.shape[0]
    plane = np.arange(n) if plane_idx is None else np.sort(np.asarray(plane_idx))
    off = np.setdiff1d(np.arange(n), plane)
    prior = _unit_prior(n_star_prior)
    m_star = homogeneous(pixels_to_normalized(uv_star, K))
    m = homogeneous(pixels_to_normalized(uv, K))
    H = np.linalg.solve(K, G @ K)
    candidates = _decompositions(H, m_star, plane, min_translation)
    if np.linalg.norm(candidates[0][1]) < min_translation:
        if prior is None:
            raise ValueError("the motion is a pure rotation (t = 0): n* and the depths "
                             "cannot be determined; pass n_star_prior")
        model = (candidates[0][0], np.zeros(3), prior, np.zeros(n), m_star)
        return _assemble(model, uv_star, uv, plane, K)
    chosen_by = "unique" if len(candidates) == 1 else "off-plane marks"
    if len(candidates) > 1 and off.size == 0:
        i, chosen_by = _planar_choice(candidates, m_star, K, X_DC_prior, prior,
                                      prior_margin_rad)
        candidates = [candidates[i]]
    models = [_model_eq16(c, m, m_star, H, off) for c in candidates]
    if refine:
        model = best_refined(models, uv_star, uv, off, K, max_nfev)
    elif len(models) > 1:
        model = _epipole_choice(models, m, m_star, H, off, K)
    else:
        model = models[0]
    return replace(_assemble(model, uv_star, uv, plane, K), chosen_by=chosen_by)


def _planar_choice(candidates, m_star, K, X_DC_prior, n_star_prior, margin_rad):
    """(index, chosen_by) of the decomposition of a planar homography kept by
    :func:`.planar_choice.choose_planar`, told which put the marks in front of both
    cameras."""
    valid = [_in_front_planar(c, m_star, K) for c in candidates]
    prior_X = None if X_DC_prior is None else as_finite_array(X_DC_prior, "X_DC_prior", (4, 4))
    return choose_planar(candidates, valid, X_DC_prior=prior_X, n_star_prior=n_star_prior,
                         margin_rad=margin_rad)


def _model_eq16(candidate, m, m_star, H, off):
    """The model (R_DC, t, n*, kappa (n,), m* (n, 3)) of one decomposition (R_DC, t, n*) of
    H: kappa of the off-plane marks by eq. 16 (0 on Pi), m, m_star (n, 3) normalized."""
    R_DC, t, n_star = candidate
    kappa = np.zeros(len(m))
    kappa[off] = _kappa_eq16(m[off], m_star[off] @ H.T, R_DC.T @ t)
    return R_DC, t, n_star, kappa, m_star


def _epipole_choice(models, m, m_star, H, off, K):
    """The unrefined choice among several models: those putting every mark in front of both
    cameras (all of them if none does), then the one whose R_DC^T t is closest to the lines
    m_j x H m*_j of the off-plane marks (eq. 15: they meet at the epipole)."""
    models = [model for model in models if np.all(model_depths(model, K) > 0)] or models
    lines = np.cross(_unit(m[off]), _unit(m_star[off] @ H.T))
    scores = [np.sum((lines @ _unit(R_DC.T @ t)) ** 2) for R_DC, t, *_ in models]
    return models[int(np.argmin(scores))]


def at_rest(uv_star, uv, K, plane_idx=None) -> Reconstruction:
    """The reconstruction of a camera that has not moved (R_DC = I, t = 0): the images
    hold no depth information, so every mark is placed on the plane n* = (0, 0, 1) at d*
    (rho*_j = 1 / (n*^T m*_j) = 1). For a task whose two images already agree (the servo
    has nothing to do, docs/method.md sec. 9); chosen_by "at rest"."""
    K = check_intrinsic_matrix(K)
    uv_star, uv = np.asarray(uv_star, dtype=float), np.asarray(uv, dtype=float)
    n = uv_star.shape[0]
    plane = np.arange(n) if plane_idx is None else np.sort(np.asarray(plane_idx))
    m_star = homogeneous(pixels_to_normalized(uv_star, K))
    model = (np.eye(3), np.zeros(3), np.array([0.0, 0.0, 1.0]), np.zeros(n), m_star)
    return replace(_assemble(model, uv_star, uv, plane, K), chosen_by="at rest")


def _in_front_planar(candidate, m_star, K) -> bool:
    """Whether a planar decomposition (R_DC, t, n*) puts every mark in front of both
    cameras and the current camera on the desired camera's side of Pi (1 - n*^T t > 0:
    the plate seen from its front by both)."""
    R_DC, t, n_star = candidate
    model = (R_DC, t, n_star, np.zeros(len(m_star)), m_star)
    return bool(np.all(model_depths(model, K) > 0) and 1.0 - n_star @ t > 0)


def _unit_prior(n_star_prior):
    if n_star_prior is None:
        return None
    prior = as_finite_array(n_star_prior, "n_star_prior", (3,))
    if np.linalg.norm(prior) == 0:
        raise ValueError("n_star_prior must be a nonzero vector")
    return prior / np.linalg.norm(prior)


def _decompositions(H, m_star, plane, min_translation):
    """[(R_DC, t, n*)] of H = R_DC^T - R_DC^T t n*^T with Z* > 0 on the plane marks.

    A pure rotation returns the single solution [(R_DC, 0, nan)].
    """
    # H = R + t_cv n^T with R = R_DC^T, t_cv = -R_DC^T t, n = n* (sec. 4 of docs/method.md).
    candidates = []
    for R_cv, t_cv, n_star in decompose_homography(H):
        if np.linalg.norm(t_cv) < min_translation:
            return [(R_cv.T, np.zeros(3), np.full(3, np.nan))]
        if np.all(m_star[plane] @ n_star > 0):  # Z*_j = d* / (n*^T m*_j) > 0 on Pi
            candidates.append((R_cv.T, -R_cv.T @ t_cv, n_star))
    if not candidates:
        raise ValueError("no decomposition of the homography puts the plane marks in front "
                         "of the cameras")
    return candidates


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _kappa_eq16(m: np.ndarray, Hm_star: np.ndarray, a: np.ndarray) -> np.ndarray:
    """k_j = -((m_j x H m*_j) . (m_j x a)) / |m_j x a|^2 in normalized coordinates (eq. 16)."""
    ma = np.cross(m, a)
    denominator = np.sum(ma**2, axis=1)
    if np.any(denominator <= 1e-24 * (a @ a)):
        raise ValueError("a mark off the plane lies at the epipole: its depth is undetermined")
    return -np.sum(np.cross(m, Hm_star) * ma, axis=1) / denominator


def _assemble(model, uv_star, uv, plane, K) -> Reconstruction:
    """Check the depths, compute rho*, G and the reprojection figure."""
    R_DC, t, n_star, kappa, m_star = model
    depths = model_depths(model, K)
    if np.any(depths <= 0):
        bad = (np.flatnonzero((depths[:len(kappa)] <= 0) | (depths[len(kappa):] <= 0))
               + 1).tolist()  # 1-based, the paper's numbering
        raise ValueError(f"marks {bad} are reconstructed behind a camera")
    residuals = model_residuals(model, uv_star, uv, K).reshape(-1, 2)
    H = R_DC.T - np.outer(R_DC.T @ t, n_star)
    return Reconstruction(
        R_DC=R_DC, t=np.asarray(t, dtype=float), n_star=n_star, kappa=kappa,
        rho_star=depths[:len(kappa)], G=K @ H @ np.linalg.inv(K),
        uv_star=m_star[:, :2] @ K[:2, :2].T + K[:2, 2], plane_idx=plane,
        rms_reprojection_px=float(np.sqrt(np.mean(np.sum(residuals**2, axis=1)))))


#: The confidence of the reprojection test of :func:`check_reconstruction`: a correct
#: reconstruction with Gaussian centroid noise of the assumed sigma fails it once in 1000.
REPROJECTION_CONFIDENCE = 0.999


@dataclass(frozen=True)
class ReconstructionQuality:
    """How far a reconstruction can be trusted, at an assumed centroid noise sigma_px.

    Attributes:
        sigma_px: the assumed noise of every centroid coordinate, in both images (px).
        rms_reprojection_px: the reconstruction's RMS reprojection error (px).
        max_rms_px: the largest RMS reprojection error a correct reconstruction shows at
            that noise with probability REPROJECTION_CONFIDENCE: sigma sqrt(q / (2n)), q
            the chi-square quantile with 2n - 8 - n_off degrees of freedom (the residuals
            of the 4n image coordinates after fitting 8 + n_off + 2n unknowns); inf when
            there are no such degrees of freedom (the fit is exact whatever the images).
        rho_star_error: (n,) the standard deviation of each rho*_j relative to rho*_j that
            the noise gives (the bundle adjustment linearized at the reconstruction:
            covariance sigma^2 (J^T J)^-1); inf where the images do not determine it
            (e.g. a pure rotation: n* is unobservable).
    """

    sigma_px: float
    rms_reprojection_px: float
    max_rms_px: float
    rho_star_error: np.ndarray


def chi2_quantile(q: float, dof: int) -> float:
    """The q-quantile of the chi-square law with dof degrees of freedom: its CDF is the
    regularized lower incomplete gamma P(dof / 2, x / 2), so x = 2 P^-1(dof / 2, q)
    (scipy.special, which scipy.optimize loads anyway; scipy.stats would cost a rendered
    run about 20 MB of memory more)."""
    return 2.0 * float(gammaincinv(0.5 * dof, q))


def reconstruction_quality(recon: Reconstruction, K, sigma_px: float) -> ReconstructionQuality:
    """The :class:`ReconstructionQuality` of ``recon`` at the centroid noise sigma_px (> 0)."""
    K = check_intrinsic_matrix(K)
    sigma_px = check_positive_scalar(sigma_px, "sigma_px")
    n = len(recon.kappa)
    off = np.setdiff1d(np.arange(n), recon.plane_idx)
    m_star = homogeneous(pixels_to_normalized(recon.uv_star, K))
    x0, _, jacobian = bundle((recon.R_DC, recon.t, recon.n_star, recon.kappa, m_star), off, K)
    dof = 2 * n - 8 - off.size
    max_rms = (sigma_px * float(np.sqrt(chi2_quantile(REPROJECTION_CONFIDENCE, dof) / (2 * n)))
               if dof > 0 else np.inf)
    J = jacobian(x0)
    # d rho*_j / dx with rho*_j = 1 / (n*^T m*_j - k_j) (unknowns of bundle, dn at 0):
    E = np.linalg.svd(recon.n_star[None, :])[2][1:].T
    G = np.zeros((n, x0.size))
    G[:, 6:8] = m_star @ E
    G[off, 8 + np.arange(off.size)] = -1.0
    cols = 8 + off.size + 2 * np.arange(n)
    G[np.arange(n), cols], G[np.arange(n), cols + 1] = recon.n_star[0], recon.n_star[1]
    G *= -(recon.rho_star**2)[:, None]
    _, singular, Vt = np.linalg.svd(J, full_matrices=False)
    if singular[-1] <= 1e-12 * singular[0]:
        error = np.full(n, np.inf)
    else:
        W = (G @ Vt.T) / singular  # rows g_j^T V S^-1: var_j = sigma^2 |W_j|^2
        error = sigma_px * np.linalg.norm(W, axis=1) / recon.rho_star
    return ReconstructionQuality(sigma_px, float(recon.rms_reprojection_px), max_rms, error)


def check_reconstruction(recon: Reconstruction, K, *, sigma_px: float,
                         max_rho_star_error: float) -> ReconstructionQuality:
    """Refuse a reconstruction the images do not support (docs/method.md sec. 9.11).

    Two tests at the assumed centroid noise sigma_px (px, > 0):

    1. the RMS reprojection error above what that noise explains
       (:class:`ReconstructionQuality` ``max_rms_px``): the images are not two views of
       one rigid scene through the model camera, e.g. two marks swapped in one image;
    2. the rho*_j badly determined: the relative standard deviation of some rho*_j above
       max_rho_star_error (e.g. a near-pure rotation: little translation between the
       images, so n* and the depths rest on a few pixels of parallax).

    Returns the quality when both pass. Raises ValueError naming the test, the figure and
    its threshold.
    """
    check_positive_scalar(max_rho_star_error, "max_rho_star_error")
    quality = reconstruction_quality(recon, K, sigma_px)
    if quality.rms_reprojection_px > quality.max_rms_px:
        raise ValueError(
            f"the reprojection error {quality.rms_reprojection_px:.3g} px RMS exceeds the "
            f"{quality.max_rms_px:.3g} px that {sigma_px:.3g} px of centroid noise explains: "
            "the two images are not views of one rigid scene (wrong correspondences?)")
    worst = int(np.argmax(quality.rho_star_error))
    if not quality.rho_star_error[worst] <= max_rho_star_error:
        figure = ("undetermined" if not np.isfinite(quality.rho_star_error[worst]) else
                  f"uncertain by {100 * quality.rho_star_error[worst]:.0f} %")
        raise ValueError(
            f"badly conditioned: rho* of mark {worst + 1} {figure} at {sigma_px:.3g} px of "
            f"centroid noise (the limit {100 * max_rho_star_error:.0f} %; |t| = "
            f"{np.linalg.norm(recon.t):.3g} d*: too little translation between the images?)")
    return quality
