"""Mark extraction, matching and tracking against synthetic images of known disks.

Ground truth: disks drawn 8x larger with cv2.circle (sub-pixel centre through shift=) and
reduced with INTER_AREA, so each pixel holds the disk's coverage. Pixel convention under test:
pixel index (i, j) has its centre at (u, v) = (j + 0.5, i + 0.5) (ivs_drake.core.features).
"""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from ivs_drake.core.features import MarkTracker, extract_blobs, match_marks

SUPERSAMPLE = 8
SHIFT_BITS = 4
BACKGROUND, WHITE = 40, 230
PARAMS = {"threshold": 135, "min_area_px": 12, "max_area_px": 2000}


def render_disks(uv, radius_px, width=320, height=240, noise_sigma=0.0, seed=0):
    """(H, W) uint8 image of white disks of centres uv (n, 2) (module convention), radii (n,)."""
    S, scale = SUPERSAMPLE, 1 << SHIFT_BITS
    big = np.full((height * S, width * S), BACKGROUND, np.uint8)
    for (u, v), r in zip(np.asarray(uv, float), np.broadcast_to(radius_px, len(uv))):
        # Continuous coordinate u is big-pixel index u * S - 0.5 (big pixel centres at +0.5).
        centre = (round((u * S - 0.5) * scale), round((v * S - 0.5) * scale))
        cv2.circle(big, centre, round(r * S * scale), WHITE, -1, cv2.LINE_8, SHIFT_BITS)
    image = cv2.resize(big, (width, height), interpolation=cv2.INTER_AREA).astype(float)
    if noise_sigma:
        image += np.random.default_rng(seed).normal(0.0, noise_sigma, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def spread_marks(rng, n, width=320, height=240, spacing_px=30.0, border_px=20.0):
    """n random centres, pairwise at least spacing_px apart, border_px inside the image."""
    uv = []
    for _ in range(100 * n):
        if len(uv) == n:
            break
        p = rng.uniform([border_px, border_px], [width - border_px, height - border_px])
        if all(np.linalg.norm(p - q) >= spacing_px for q in uv):
            uv.append(p)
    assert len(uv) == n, "spread_marks: no room for that many marks"
    return np.array(uv)


def binary_centroids(gray, threshold):
    """The plain centroid of each thresholded region (the alternative compared with)."""
    _, mask = cv2.threshold(gray, threshold, 255, cv2.THRESH_BINARY)
    _, _, _, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return centroids[1:] + 0.5


def centroid_errors(blob_uv, true_uv):
    uv, found = match_marks(blob_uv, true_uv, gate_px=2.0)
    assert found.all()
    return np.linalg.norm(uv - true_uv, axis=1)


def test_pixel_convention_index_plus_half():
    # A pattern symmetric about pixel (row 50, column 70) has its centroid at that pixel's
    # centre (u, v) = (70.5, 50.5); a 2x2 block of rows 49-50, columns 69-70 at their shared
    # corner (70, 50).
    image = np.full((120, 160), BACKGROUND, np.uint8)
    image[49:52, 69:72] = [[90, 150, 90], [150, 230, 150], [90, 150, 90]]
    np.testing.assert_allclose(extract_blobs(image, **PARAMS | {"min_area_px": 1}).uv,
                               [[70.5, 50.5]], atol=1e-9)
    image = np.full((120, 160), BACKGROUND, np.uint8)
    image[49:51, 69:71] = 230
    np.testing.assert_allclose(extract_blobs(image, **PARAMS | {"min_area_px": 1}).uv,
                               [[70.0, 50.0]], atol=1e-9)


@pytest.mark.parametrize("noise_sigma", [0.0, 3.0])
def test_centroids_within_a_tenth_of_a_pixel(noise_sigma):
    rng = np.random.default_rng(1)
    weighted, binary = [], []
    for trial in range(20):
        true_uv = spread_marks(rng, 11)
        radius = rng.uniform(3.0, 10.0, 11)
        image = render_disks(true_uv, radius, noise_sigma=noise_sigma, seed=trial)
        blobs = extract_blobs(image, **PARAMS)
        assert len(blobs) == 11
        weighted.append(centroid_errors(blobs.uv, true_uv))
        binary.append(centroid_errors(binary_centroids(image, PARAMS["threshold"]), true_uv))
        np.testing.assert_allclose(np.sort(blobs.area_px), np.sort(np.pi * radius**2), rtol=0.2)
    weighted, binary = np.concatenate(weighted), np.concatenate(binary)
    print(
        f"\ncentroid error (noise sigma {noise_sigma}), px: weighted max {weighted.max():.4f} "
        f"median {np.median(weighted):.4f}; binary max {binary.max():.4f} "
        f"median {np.median(binary):.4f}"
    )
    assert weighted.max() < 0.1
    assert np.median(weighted) < np.median(binary)


def test_colour_inputs_give_the_grey_result():
    true_uv = spread_marks(np.random.default_rng(2), 5)
    gray = render_disks(true_uv, 5.0)
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    rgba = np.dstack([rgb, np.full(gray.shape, 255, np.uint8)])
    expected = extract_blobs(gray, **PARAMS).uv
    np.testing.assert_allclose(extract_blobs(rgb, **PARAMS).uv, expected, atol=1e-12)
    np.testing.assert_allclose(extract_blobs(rgba, **PARAMS).uv, expected, atol=1e-12)


def test_small_noise_blobs_and_large_regions_are_ignored():
    rng = np.random.default_rng(3)
    true_uv = spread_marks(rng, 6, spacing_px=40.0)
    image = render_disks(true_uv, 6.0)
    noise = np.zeros(image.shape, bool)
    noise[rng.integers(0, 240, 60), rng.integers(0, 320, 60)] = True  # 1-4 px specks
    image[noise] = 255
    image[200:240, 0:60] = 255  # a large bright area (2400 px > max_area_px)
    blobs = extract_blobs(image, **PARAMS)
    _, found = match_marks(blobs.uv, true_uv, gate_px=1.0)
    # Specks that fell on a disk only brighten it; only specks off the disks could be blobs.
    assert found.all() and len(blobs) == 6
    assert np.all(blobs.area_px >= PARAMS["min_area_px"])


def test_border_touching_blob_is_flagged():
    image = render_disks([[3.0, 100.0], [100.0, 100.0]], 6.0)
    blobs = extract_blobs(image, **PARAMS)
    order = np.argsort(blobs.uv[:, 0])
    assert blobs.touches_border[order].tolist() == [True, False]


def test_no_blob_gives_empty_arrays():
    blobs = extract_blobs(np.full((240, 320), BACKGROUND, np.uint8), **PARAMS)
    assert blobs.uv.shape == (0, 2) and blobs.area_px.shape == (0,)
    uv, found = match_marks(blobs.uv, [[10.0, 10.0]], gate_px=5.0)
    assert not found.any() and np.isnan(uv).all()


def test_hidden_disk_is_reported_missing_not_invented():
    true_uv = spread_marks(np.random.default_rng(4), 8)
    image = render_disks(np.delete(true_uv, 3, axis=0), 6.0)
    uv, found = match_marks(extract_blobs(image, **PARAMS).uv, true_uv, gate_px=10.0)
    assert found.tolist() == [k != 3 for k in range(8)]
    assert np.isnan(uv[3]).all()
    np.testing.assert_allclose(np.delete(uv, 3, axis=0), np.delete(true_uv, 3, axis=0), atol=0.1)


def test_swapped_blob_order_is_assigned_correctly():
    rng = np.random.default_rng(5)
    expected = spread_marks(rng, 10)
    blob_uv = expected + rng.normal(0.0, 1.0, expected.shape)
    perm = rng.permutation(10)
    uv, found = match_marks(blob_uv[perm], expected, gate_px=5.0)
    assert found.all()
    np.testing.assert_array_equal(uv, blob_uv)
    # Two close marks with their blobs listed in reverse order.
    uv, found = match_marks([[14.0, 0.0], [0.5, 0.0]], [[0.0, 0.0], [12.0, 0.0]], gate_px=6.0)
    np.testing.assert_array_equal(uv, [[0.5, 0.0], [14.0, 0.0]])


def test_blob_beyond_the_gate_is_missing():
    expected = np.array([[50.0, 50.0], [150.0, 50.0]])
    uv, found = match_marks([[50.0, 50.0], [150.0, 56.5]], expected, gate_px=6.0)
    assert found.tolist() == [True, False] and np.isnan(uv[1]).all()


def test_assignment_maximizes_pairs_inside_the_gate():
    # Raw minimum total distance would pair A with b2 (5.05 px, beyond the 5 px gate) and lose
    # A; the gated assignment keeps both marks: A-b1 (4.90 px) and B-b2 (5.00 px).
    A, B = [0.0, 0.0], [1.0, 0.0]
    b1 = [1.0, 4.8]
    b2 = [0.75, np.sqrt(25.0 - 0.25**2)]
    uv, found = match_marks([b1, b2], [A, B], gate_px=5.0)
    assert found.all()
    np.testing.assert_allclose(uv, [b1, b2])


def accelerating_track(n_frames, accel_px=2.5):
    """Marks moving with a growing displacement per frame: k * accel_px along a direction."""
    rng = np.random.default_rng(6)
    start = spread_marks(rng, 6, width=640, height=480, spacing_px=60.0, border_px=80.0)
    direction = np.array([0.8, 0.6])
    steps = accel_px * np.arange(n_frames)
    offsets = np.cumsum(steps)[:, None] * direction
    return start[None] + offsets[:, None, :]


def test_tracker_follows_fast_marks_with_its_prediction():
    track = accelerating_track(8)  # up to 17.5 px per frame, the prediction is off by 2.5 px
    tracker = MarkTracker(track[0], gate_px=4.0)
    for frame in track:
        uv, found = tracker.update(frame[::-1])  # blobs listed in another order
        assert found.all()
        np.testing.assert_allclose(uv, frame)
    # Matching to the last positions alone (no prediction) loses them.
    _, found = match_marks(track[-1], track[-2], gate_px=4.0)
    assert not found.any()


def test_tracker_reports_a_hidden_mark_and_finds_it_again_near_its_prediction():
    uv0 = np.array([[50.0, 50.0], [150.0, 60.0], [250.0, 70.0]])
    velocity = np.array([2.0, 1.0])
    tracker = MarkTracker(uv0, gate_px=3.0)
    for k in range(3):
        uv, found = tracker.update(uv0 + k * velocity)
        assert found.all()
    frozen = tracker.predicted_uv[1].copy()  # its prediction for frame 3
    for k in range(3, 6):  # mark 1 hidden for three frames
        uv, found = tracker.update(np.delete(uv0 + k * velocity, 1, axis=0))
        assert found.tolist() == [True, False, True] and np.isnan(uv[1]).all()
        np.testing.assert_allclose(tracker.predicted_uv[1], frozen)
    # It reappears 2.8 px from its frozen prediction: found again.
    blobs = np.vstack([uv0[[0, 2]] + 6 * velocity, frozen + [2.8, 0.0]])
    uv, found = tracker.update(blobs)
    assert found.all()
    np.testing.assert_allclose(uv[1], frozen + [2.8, 0.0])
    # A mark that reappears beyond the gate of its prediction stays lost.
    tracker = MarkTracker(uv0, gate_px=3.0)
    tracker.update(uv0[[0, 2]])
    uv, found = tracker.update(np.vstack([uv0[[0, 2]], uv0[1] + [0.0, 3.5]]))
    assert found.tolist() == [True, False, True]


def test_a_tracker_copy_goes_on_alone():
    track = accelerating_track(6)
    tracker = MarkTracker(track[0], gate_px=4.0)
    for frame in track[:3]:
        tracker.update(frame)
    twin = tracker.copy()
    before = tracker.predicted_uv, tracker.uv, tracker.found
    for frame in track[3:]:  # the copy keeps following the marks with the same prediction
        uv, found = twin.update(frame)
        assert found.all()
        np.testing.assert_allclose(uv, frame)
    for kept, now in zip(before, (tracker.predicted_uv, tracker.uv, tracker.found)):
        np.testing.assert_array_equal(kept, now)  # the original did not move
    # The original, updated with the same frames, ends where the copy did.
    for frame in track[3:]:
        tracker.update(frame)
    np.testing.assert_array_equal(tracker.predicted_uv, twin.predicted_uv)


def test_timing_640x480(capsys):
    """Measurement only (no timed assertion): extract_blobs + match_marks on a 640x480 frame."""
    rng = np.random.default_rng(7)
    true_uv = spread_marks(rng, 11, width=640, height=480, spacing_px=50.0)
    gray = render_disks(true_uv, 8.0, width=640, height=480)
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    times = []
    for _ in range(60):
        start = time.perf_counter()
        _, found = match_marks(extract_blobs(rgb, **PARAMS).uv, true_uv, gate_px=5.0)
        times.append(time.perf_counter() - start)
    assert found.all()
    with capsys.disabled():
        print(f"\nextract_blobs + match_marks, 640x480 RGB, 11 marks: median "
              f"{1e3 * np.median(times[10:]):.2f} ms, min {1e3 * np.min(times):.2f} ms")


def test_bad_input_raises():
    image = render_disks([[50.0, 50.0]], 5.0)
    with pytest.raises(ValueError, match="dtype uint8"):
        extract_blobs(image.astype(float), **PARAMS)
    with pytest.raises(ValueError, match="shape"):
        extract_blobs(np.zeros((10, 10, 2), np.uint8), **PARAMS)
    with pytest.raises(ValueError, match="dtype uint8"):
        extract_blobs([[0, 1]], **PARAMS)
    with pytest.raises(ValueError, match="threshold"):
        extract_blobs(image, threshold=300, min_area_px=1, max_area_px=10)
    with pytest.raises(ValueError, match="min_area_px"):
        extract_blobs(image, threshold=100, min_area_px=-1, max_area_px=10)
    with pytest.raises(ValueError, match="max_area_px"):
        extract_blobs(image, threshold=100, min_area_px=20, max_area_px=10)
    with pytest.raises(ValueError, match="threshold"):
        extract_blobs(image, threshold=np.nan, min_area_px=1, max_area_px=10)
    with pytest.raises(TypeError):
        extract_blobs(image)  # the parameters are required keywords
    with pytest.raises(ValueError, match="expected_uv contains NaN"):
        match_marks([[1.0, 2.0]], [[np.nan, 2.0]], gate_px=1.0)
    with pytest.raises(ValueError, match="gate_px"):
        match_marks([[1.0, 2.0]], [[1.0, 2.0]], gate_px=-1.0)
    with pytest.raises(ValueError, match="blob_uv"):
        match_marks([[1.0, 2.0, 3.0]], [[1.0, 2.0]], gate_px=1.0)
    with pytest.raises(ValueError, match="blob_uv contains NaN"):
        match_marks([[np.nan, 2.0]], [[1.0, 2.0]], gate_px=1.0)
    with pytest.raises(ValueError, match="initial_uv"):
        MarkTracker([[np.inf, 0.0]], gate_px=1.0)
    with pytest.raises(ValueError, match="gate_px"):
        MarkTracker([[0.0, 0.0]], gate_px=0.0)
