"""Pinhole camera intrinsics, projection and pixel <-> normalized conversion.

Conventions (docs/method.md sec. 2): a point X_C = (X, Y, Z) in the camera frame C
(+z optical axis, +x image right, +y image down) has normalized coordinates
``m = [x, y, 1] = X_C / Z`` and pixel coordinates ``p = A m`` with

    A = [[f p_u, -f p_u cot(theta), u0],
         [0,      f p_v / sin(theta), v0],
         [0,      0,                  1]]

Pixel arrays are named ``uv`` (n, 2) and normalized arrays ``xy`` (n, 2) and never
share a name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import as_finite_array, as_points


@dataclass(frozen=True)
class Intrinsics:
    """Intrinsic parameters of a pinhole camera with skew.

    Attributes:
        fx: f p_u, focal length in pixels along u (> 0).
        fy: f p_v / sin(theta), focal length in pixels along v (> 0).
        cx, cy: principal point (u0, v0) in pixels.
        skew: -f p_u cot(theta), the (0, 1) entry of A, in pixels (0 for square pixels).
        width, height: image size in pixels (> 0); the image is [0, width] x [0, height].
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    skew: float = 0.0

    def __post_init__(self):
        for name in ("fx", "fy", "cx", "cy", "skew"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise ValueError(f"Intrinsics.{name} must be finite, got {value}")
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"Intrinsics focal lengths must be > 0, got fx={self.fx}, fy={self.fy}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(
                f"Intrinsics image size must be > 0, got {self.width} x {self.height}"
            )

    @property
    def K(self) -> np.ndarray:
        """The (3, 3) intrinsic matrix A (the paper's A, OpenCV's K)."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, K, width: int, height: int) -> Intrinsics:
        """Intrinsics from a (3, 3) upper-triangular matrix A and the image size."""
        K = check_intrinsic_matrix(K)
        return cls(K[0, 0], K[1, 1], K[0, 2], K[1, 2], int(width), int(height), K[0, 1])


def check_intrinsic_matrix(K) -> np.ndarray:
    """Return K as a (3, 3) array, raising ValueError unless it is a valid A."""
    K = as_finite_array(K, "K", (3, 3))
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ValueError(f"K is singular or has a non-positive focal length: diag = {np.diag(K)}")
    # np.allclose(K[2], [0, 0, 1])'s tolerances, written out (checked at every video frame).
    if K[1, 0] != 0.0 or not (abs(K[2, 0]) <= 1e-8 and abs(K[2, 1]) <= 1e-8
                              and abs(K[2, 2] - 1.0) <= 1e-8 + 1e-5):
        raise ValueError("K must be upper triangular with last row [0, 0, 1]")
    return K


def project(p_CP, K) -> np.ndarray:
    """Pixel coordinates (n, 2) of points (n, 3) expressed in the camera frame C.

    Raises ValueError when a point is not strictly in front of the camera (Z <= 0).
    """
    return normalized_to_pixels(project_normalized(p_CP), K)


def project_normalized(p_CP) -> np.ndarray:
    """Normalized coordinates xy = (X/Z, Y/Z), (n, 2), of points (n, 3) in frame C."""
    p_CP = as_points(p_CP, "p_CP", dim=3)
    Z = p_CP[:, 2]
    if np.any(Z <= 0):
        bad = np.flatnonzero(Z <= 0).tolist()
        raise ValueError(f"points {bad} are behind the camera or on its plane (Z <= 0)")
    return p_CP[:, :2] / Z[:, None]


def pixels_to_normalized(uv, K) -> np.ndarray:
    """Normalized coordinates (n, 2) of pixel coordinates (n, 2): m = A^-1 p."""
    return pixels_to_normalized_unchecked(as_points(uv, "uv"), check_intrinsic_matrix(K))


def normalized_to_pixels(xy, K) -> np.ndarray:
    """Pixel coordinates (n, 2) of normalized coordinates (n, 2): p = A m."""
    return normalized_to_pixels_unchecked(as_points(xy, "xy"), check_intrinsic_matrix(K))


def pixels_to_normalized_unchecked(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """m = A^-1 p of pixels uv (..., 2), normalized xy (..., 2); unchecked: for validated
    data in inner loops (:func:`pixels_to_normalized` validates)."""
    xy = np.empty(uv.shape)
    xy[..., 1] = (uv[..., 1] - K[1, 2]) / K[1, 1]
    xy[..., 0] = (uv[..., 0] - K[0, 2] - K[0, 1] * xy[..., 1]) / K[0, 0]
    return xy


def normalized_to_pixels_unchecked(xy: np.ndarray, K: np.ndarray) -> np.ndarray:
    """p = A m of normalized xy (..., 2), pixels uv (..., 2); unchecked: for validated
    data in inner loops (:func:`normalized_to_pixels` validates)."""
    return xy @ K[:2, :2].T + K[:2, 2]


def homogeneous(points) -> np.ndarray:
    """Append a column of ones: (n, k) -> (n, k + 1)."""
    points = np.asarray(points, dtype=float)
    return np.column_stack([points, np.ones(points.shape[0])])


def border_margin(uv, width: float, height: float) -> np.ndarray:
    """Smallest distance (n,) of each pixel point to the image border, negative outside.

    The image is the rectangle [0, width] x [0, height] (pixel edges, docs/method.md sec. 2).
    """
    return border_margin_unchecked(as_points(uv, "uv"), width, height)


def border_margin_unchecked(uv: np.ndarray, width: float, height: float) -> np.ndarray:
    """:func:`border_margin` of pixels uv (..., 2) (any leading shape) without validation
    (NaN for a NaN point): for validated data in inner loops."""
    u, v = uv[..., 0], uv[..., 1]
    return np.minimum(np.minimum(u, width - u), np.minimum(v, height - v))


#: A mark's disk closer than this to the border (pixels, beyond its image radius) touches
#: it: a real extractor drops a blob cut by the border.
BORDER_TOUCH_PX = 1.5


def disk_touches_border(margin_px, radius_px):
    """Whether a mark's disk touches the image border (bool, (n,) for arrays): its centre's
    border margin (pixels, :func:`border_margin`; negative outside, -inf behind the camera)
    below its image radius radius_px plus :data:`BORDER_TOUCH_PX`. The one definition the
    true camera's first-image test, the supervisor's ground truth and the set-up share."""
    return margin_px < radius_px + BORDER_TOUCH_PX
