"""Image features: centres of gravity of the white marks, matched to the marks they image.

The paper's features are the pixel coordinates of the marks' centres of gravity,
s = [p_1 ... p_n] (docs/method.md sec. 1). Marks are white disks on dark plates, the background is
dark, so a global threshold separates them.

Pixel convention. The image is the continuous rectangle [0, W] x [0, H]; the pixel of index
(row i, column j) covers [j, j + 1] x [i, i + 1], so its centre is at

    (u, v) = (j + 0.5, i + 0.5).

All ``uv`` arrays here are in that convention, the one of :mod:`ivs_drake.core.camera`
(``border_margin`` uses the same rectangle). Drake's RgbdSensor with CameraInfo(cx, cy) puts
the projection of a point at pixel *index* K X / Z - 0.5 (tests/drake/test_drake_camera.py checks it); so with the Drake
camera built with cx = W/2, cy = H/2, ``uv`` = K X / Z with the same K: the vision code then
uses K unchanged, with u0 = W/2, v0 = H/2. (With the index convention instead, the vision
intrinsics would be cx - 0.5, cy - 0.5; here the +0.5 goes on the centroid.) Measured on
RgbdSensor renderings of thin disks facing the camera (tests/drake/test_arm_model.py): centroid - K X / Z
within 0.08 px, mean offset below 0.03 px. Beware: Drake's CameraInfo(width, height, fov_y) sets
cx = W/2 - 0.5, cy = H/2 - 0.5; build it with explicit cx = W/2, cy = H/2.

Centroid. Each connected region (8-connected pixels strictly above ``threshold``) is grown by
one pixel, to include its partly covered edge pixels below the threshold, and its centre of
gravity is weighted by the grey level above the local background: sum(w u) / sum(w) with
w = max(g - b, 0), b the mean grey level of the pixels around the region (within 2 px of its
bounding box) that are neither above the threshold nor in the grown region. On anti-aliased
synthetic disks (radius 3-10 px, 220 disks) this was within 0.017 px of the true centre
(0.025 px with grey-level noise sigma 3), against 0.27 px (0.20 px) for the plain binary
centroid of the thresholded region, and 0.15 px for grey-level weights over the thresholded
region alone: so it is the one kept (tests/core/test_features.py prints the comparison). Shading across a mark would pull it
towards the mark's bright side (under directional lights a flat disk is evenly lit). Regions
are found by their external contours (a region inside a hole of another one is ignored).

Correspondence. At the start the marks' image positions are given by the initialisation (in
simulation: projected or taken from the label image of the first frame, standing in for the
operator who points the marks out on a real setup); afterwards :class:`MarkTracker` matches
frame to frame. A mark not found within the gate is reported missing, never guessed.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from ._checks import as_finite_array, as_points

#: The centroid window extends this many pixels around a region, for the background ring.
_PAD_PX = 2
#: A region grows by one pixel (its 8-neighbours) to include its partly covered edge pixels.
_GROW_KERNEL = np.ones((3, 3), np.uint8)


@dataclass(frozen=True)
class Blobs:
    """Bright regions of one image.

    Attributes:
        uv: (m, 2) intensity-weighted centres of gravity, pixels (convention of this module).
        area_px: (m,) areas in pixels (number of pixels above the threshold).
        touches_border: (m,) True when the region reaches the first or last row or column
            (the mark is probably cut by the image border and its centroid biased).
    """

    uv: np.ndarray
    area_px: np.ndarray
    touches_border: np.ndarray

    def __len__(self) -> int:
        return self.uv.shape[0]


def to_gray(image) -> np.ndarray:
    """(H, W) uint8 grey image from an (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA uint8 array."""
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise ValueError(f"image must have dtype uint8, got {image.dtype}")
    if image.ndim == 2:
        gray = image
    elif image.ndim == 3 and image.shape[2] == 3:
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    elif image.ndim == 3 and image.shape[2] == 4:
        gray = cv2.cvtColor(image, cv2.COLOR_RGBA2GRAY)
    else:
        raise ValueError(f"image must have shape (H, W), (H, W, 3) or (H, W, 4), got {image.shape}")
    if gray.shape[0] < 1 or gray.shape[1] < 1:
        raise ValueError(f"image is empty: shape {image.shape}")
    return np.ascontiguousarray(gray)


def extract_blobs(image, *, threshold: float, min_area_px: float, max_area_px: float) -> Blobs:
    """Centres of gravity of the bright regions of ``image``.

    Args:
        image: (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA, dtype uint8.
        threshold: grey level in [0, 255); pixels strictly brighter belong to marks.
        min_area_px: regions with fewer pixels are noise and dropped (> 0).
        max_area_px: regions with more pixels are not marks and dropped (>= min_area_px).

    Returns:
        Blobs, in no meaningful order (use :func:`match_marks`). Regions are 8-connected.
    """
    gray = to_gray(image)
    threshold = _finite_scalar(threshold, "threshold")
    if not 0.0 <= threshold < 255.0:
        raise ValueError(f"threshold must be in [0, 255), got {threshold}")
    min_area_px = _finite_scalar(min_area_px, "min_area_px")
    max_area_px = _finite_scalar(max_area_px, "max_area_px")
    if min_area_px <= 0:
        raise ValueError(f"min_area_px must be > 0, got {min_area_px}")
    if max_area_px < min_area_px:
        raise ValueError(f"max_area_px ({max_area_px}) must be >= min_area_px ({min_area_px})")

    _, mask = cv2.threshold(gray, threshold, 1, cv2.THRESH_BINARY)
    # External contours find the regions much faster than connectedComponentsWithStats
    # (0.1 ms against 1.6 ms on a 640x480 frame); each region is then rebuilt in its window.
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    height, width = gray.shape
    uv, area, touches = [], [], []
    for contour in contours:
        x0, y0, w, h = cv2.boundingRect(contour)
        if w * h < min_area_px:
            continue
        rows = slice(max(y0 - _PAD_PX, 0), min(y0 + h + _PAD_PX, height))
        cols = slice(max(x0 - _PAD_PX, 0), min(x0 + w + _PAD_PX, width))
        region = np.zeros((rows.stop - rows.start, cols.stop - cols.start), np.uint8)
        cv2.drawContours(region, [contour], -1, 1, cv2.FILLED, offset=(-cols.start, -rows.start))
        region &= mask[rows, cols]
        count = cv2.countNonZero(region)
        if not min_area_px <= count <= max_area_px:
            continue
        u, v = _weighted_centroid(gray[rows, cols], mask[rows, cols], region)
        uv.append((u + cols.start, v + rows.start))
        area.append(count)
        touches.append(x0 == 0 or y0 == 0 or x0 + w == width or y0 + h == height)
    return Blobs(
        uv=np.array(uv, dtype=float).reshape(-1, 2),
        area_px=np.array(area, dtype=float),
        touches_border=np.array(touches, dtype=bool),
    )


def match_marks(blob_uv, expected_uv, *, gate_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Gated one-to-one assignment of detected blobs to the marks' expected positions.

    Minimizes the total distance between expected positions and assigned blobs, among the
    assignments with the most pairs closer than ``gate_px`` (scipy's linear_sum_assignment,
    an out-of-gate pair costing more than all in-gate pairs together). Pairs farther than
    ``gate_px`` are rejected: that mark is reported missing.

    Args:
        blob_uv: (m, 2) detected centroids, pixels; m may be 0.
        expected_uv: (n, 2) expected positions of the n marks, pixels (finite).
        gate_px: largest accepted distance, pixels (> 0).

    Returns:
        uv: (n, 2) matched centroid of each mark, NaN rows for missing marks.
        found: (n,) bool, True where a blob was assigned.
    """
    blob_uv = _points_or_empty(blob_uv, "blob_uv")
    expected_uv = as_points(expected_uv, "expected_uv")
    gate_px = _finite_scalar(gate_px, "gate_px")
    if gate_px <= 0:
        raise ValueError(f"gate_px must be > 0, got {gate_px}")
    n = expected_uv.shape[0]
    uv = np.full((n, 2), np.nan)
    found = np.zeros(n, dtype=bool)
    if blob_uv.shape[0] == 0:
        return uv, found
    distance = np.linalg.norm(expected_uv[:, None, :] - blob_uv[None, :, :], axis=2)
    inside = distance <= gate_px
    out_of_gate_cost = gate_px * (min(n, blob_uv.shape[0]) + 1)
    marks, blobs = linear_sum_assignment(np.where(inside, distance, out_of_gate_cost))
    ok = inside[marks, blobs]
    uv[marks[ok]] = blob_uv[blobs[ok]]
    found[marks[ok]] = True
    return uv, found


class MarkTracker:
    """Frame-to-frame correspondence of n marks, with a constant-velocity prediction.

    Each frame, the expected position of a mark is its last found position plus its last
    displacement per frame (zero until it has been found in two consecutive frames); a lost
    mark keeps its last prediction, frozen, and is found again only by a blob within
    ``gate_px`` of it. The displacement is per frame: call :meth:`update` once per image at a
    constant frame rate.

    Args:
        initial_uv: (n, 2) positions of the marks in the first image, pixels, given by the
            initialisation (module docstring): they fix which mark is which.
        gate_px: largest accepted distance to the prediction, pixels (> 0).
    """

    def __init__(self, initial_uv, *, gate_px: float):
        self._predicted = as_points(initial_uv, "initial_uv").copy()
        gate_px = _finite_scalar(gate_px, "gate_px")
        if gate_px <= 0:
            raise ValueError(f"gate_px must be > 0, got {gate_px}")
        self.gate_px = gate_px
        n = self._predicted.shape[0]
        self._velocity = np.zeros((n, 2))
        self._uv = np.full((n, 2), np.nan)
        self._found = np.zeros(n, dtype=bool)

    def copy(self) -> MarkTracker:
        """An independent tracker in the same state (its arrays copied)."""
        twin = copy.copy(self)  # then its own arrays
        twin._predicted, twin._velocity = self._predicted.copy(), self._velocity.copy()
        twin._uv, twin._found = self._uv.copy(), self._found.copy()
        return twin

    @property
    def predicted_uv(self) -> np.ndarray:
        """(n, 2) expected positions used by the next :meth:`update`, pixels."""
        return self._predicted.copy()

    @property
    def uv(self) -> np.ndarray:
        """(n, 2) positions found by the last update, NaN rows for missing marks."""
        return self._uv.copy()

    @property
    def found(self) -> np.ndarray:
        """(n,) bool mask of the marks found by the last update."""
        return self._found.copy()

    def update(self, blob_uv) -> tuple[np.ndarray, np.ndarray]:
        """Match this frame's blobs (m, 2) to the marks; return (uv (n, 2), found (n,))."""
        uv, found = match_marks(blob_uv, self._predicted, gate_px=self.gate_px)
        both = found & self._found
        self._velocity[:] = 0.0
        self._velocity[both] = uv[both] - self._uv[both]
        self._predicted[found] = uv[found] + self._velocity[found]
        self._uv, self._found = uv, found
        return uv.copy(), found.copy()


def _weighted_centroid(gray, mask, region) -> tuple[float, float]:
    """Centroid (u, v) of one region in its window, weighted by grey level above background.

    ``gray`` (h, w) uint8 window, ``mask`` its thresholded pixels (1), ``region`` (h, w) uint8
    the region's own pixels (1). The region is grown by one pixel (8-neighbours) to take the
    partly covered edge pixels below the threshold; the background b is the mean grey level
    of the window's other pixels below the threshold, and the weights are max(g - b, 0).
    Coordinates are relative to the window's corner, pixel centres at index + 0.5.
    """
    grown = cv2.dilate(region, _GROW_KERNEL)
    ring = cv2.compare(cv2.bitwise_or(grown, mask), 0, cv2.CMP_EQ)
    background = cv2.mean(gray, mask=ring)[0]  # 0 when the ring is empty
    weight = np.zeros(gray.shape, np.float32)
    cv2.subtract(gray, background, dst=weight, mask=grown, dtype=cv2.CV_32F)
    cv2.threshold(weight, 0.0, 0.0, cv2.THRESH_TOZERO, dst=weight)
    moments = cv2.moments(weight)
    m00 = moments["m00"]
    return moments["m10"] / m00 + 0.5, moments["m01"] / m00 + 0.5


def _finite_scalar(value, name: str) -> float:
    return float(as_finite_array(value, name, ()))


def _points_or_empty(value, name: str) -> np.ndarray:
    """(m, 2) finite points; an empty input (m = 0) is allowed."""
    points = as_finite_array(value, name)
    if points.size == 0:
        return points.reshape(0, 2)
    return as_finite_array(points, name, (None, 2))
