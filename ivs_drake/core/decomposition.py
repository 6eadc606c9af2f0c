"""Decomposition of a Euclidean homography H = R + t n^T (paper sec. 3.1, eq. 12).

For the reference plane n^T X_1 = d of the first view and the motion X_2 = R X_1 + t d,
the normalized image points satisfy m_2 ~ H m_1 with H = R + t n^T. This is the SVD
construction of Faugeras and Lustman (1988) as written out by Ma, Soatto, Kosecka and
Sastry (An Invitation to 3-D Vision, 2004, sec. 5.3.3): with H scaled so that its middle
singular value is 1, H^T H = V diag(s1^2, 1, s3^2) V^T and

    u_1,2 = (sqrt(1 - s3^2) v1 +- sqrt(s1^2 - 1) v3) / sqrt(s1^2 - s3^2)
    U_i = [v2, u_i, v2 x u_i],   W_i = [H v2, H u_i, (H v2) x (H u_i)]
    R_i = W_i U_i^T,   n_i = v2 x u_i,   t_i = (H - R_i) n_i

and the pairs (R_i, -t_i, -n_i): four solutions, two of which put the plane in front of
the first camera (n^T m_1 > 0). This replaces cv2.decomposeHomographyMat, which returns
NaN for some valid homographies (seen for a camera displaced along one axis only).
"""

from __future__ import annotations

import numpy as np


def decompose_homography(H, rotation_tol: float = 1e-9) -> list[tuple[np.ndarray, ...]]:
    """All (R (3, 3), t (3,), n (3,)) with H = R + t n^T, n unit.

    Args:
        H: (3, 3) Euclidean homography with middle singular value 1.
        rotation_tol: when s1^2 - s3^2 is below this, H is a rotation: [(H, 0, nan)].

    Returns four solutions (two per sign of n), or one for a pure rotation.
    """
    H = np.asarray(H, dtype=float)
    _, sigma, Vt = np.linalg.svd(H.T @ H)
    V = Vt.T
    if np.linalg.det(V) < 0:
        V = -V
    s1, s3 = sigma[0], sigma[2]
    if s1 - s3 < rotation_tol:
        return [(H.copy(), np.zeros(3), np.full(3, np.nan))]
    s1, s3 = max(s1, 1.0), min(max(s3, 0.0), 1.0)  # round-off around s2 = 1
    v1, v2, v3 = V[:, 0], V[:, 1], V[:, 2]
    a, b, c = np.sqrt(1.0 - s3), np.sqrt(s1 - 1.0), np.sqrt(s1 - s3)
    solutions = []
    for u in ((a * v1 + b * v3) / c, (a * v1 - b * v3) / c):
        U = np.column_stack([v2, u, np.cross(v2, u)])
        W = np.column_stack([H @ v2, H @ u, np.cross(H @ v2, H @ u)])
        R = W @ U.T
        n = np.cross(v2, u)
        t = (H - R) @ n
        solutions += [(R, t, n), (R, -t, -n)]
    return solutions
