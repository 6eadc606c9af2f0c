"""The FeatureExtractor LeafSystem alone: FixValue an RGBA image of known disks, run its events.

Ground truth: disks drawn with cv2.circle on a 4x supersampled canvas (sub-pixel centres
through shift=) and area-averaged down, so the true centres are known in the module
convention (pixel centre = index + 0.5).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageRgba8U

from ivs_drake.drake.systems.feature_extractor import FeatureExtractor

WIDTH, HEIGHT, PERIOD_S = 160, 120, 0.04
SUPERSAMPLE, SHIFT_BITS = 4, 4
RADIUS_PX = 4.0
CENTRES = np.array([[30.3, 40.7], [80.55, 60.2], [120.9, 30.35], [50.1, 95.6]])


def rgba_image(uv, radius_px=RADIUS_PX) -> ImageRgba8U:
    """An ImageRgba8U with white disks of centres uv (m, 2) on a dark background."""
    S, scale = SUPERSAMPLE, 1 << SHIFT_BITS
    big = np.full((HEIGHT * S, WIDTH * S), 20, np.uint8)
    for u, v in np.asarray(uv, float).reshape(-1, 2):
        centre = (round((u * S - 0.5) * scale), round((v * S - 0.5) * scale))
        cv2.circle(big, centre, round(radius_px * S * scale), 250, -1, cv2.LINE_8, SHIFT_BITS)
    gray = cv2.resize(big, (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA)
    image = ImageRgba8U(WIDTH, HEIGHT)
    image.mutable_data[:, :, :3] = gray[:, :, None]
    image.mutable_data[:, :, 3] = 255
    return image


def make(initial_uv=CENTRES, **kwargs):
    system = FeatureExtractor(initial_uv, period_s=PERIOD_S, **kwargs)
    context = system.CreateDefaultContext()
    return system, context


def outputs(system, context):
    return (system.features_output_port().Eval(context).reshape(-1, 2),
            system.found_output_port().Eval(context))


def test_ports_and_features_of_the_current_image():
    system, context = make()
    assert system.num_marks == 4
    assert system.features_output_port().size() == 8 and system.found_output_port().size() == 4
    assert system.HasAnyDirectFeedthrough()  # the current frame, no latency
    system.color_image_input_port().FixValue(context, AbstractValue.Make(rgba_image(CENTRES)))
    features, found = outputs(system, context)  # before any event: matched to initial_uv
    assert found.all()
    np.testing.assert_allclose(features, CENTRES, atol=0.1)
    assert np.isnan(system.extractor_state(context).time_s)  # nothing committed yet


def test_centroids_of_known_disks_and_a_missing_one():
    system, context = make()
    shown = [0, 1, 3]  # disk 2 is not drawn
    system.color_image_input_port().FixValue(context, AbstractValue.Make(
        rgba_image(CENTRES[shown])))
    simulator = Simulator(system, context)
    simulator.Initialize()
    features, found = outputs(system, context)
    assert found.tolist() == [1.0, 1.0, 0.0, 1.0]
    assert np.all(np.isnan(features[2]))
    error = np.linalg.norm(features[shown] - CENTRES[shown], axis=1)
    print(f"\ncv2 disks: |centroid - true centre| max {error.max():.3f} px")
    assert error.max() < 0.1
    assert len(system.measurement_output_port().Eval(context).blobs) == 3


def test_tracking_across_frames():
    """Each frame's features come from its own image; the tracker memory advances once
    per period, so moving disks keep their identity."""
    system, context = make(gate_px=8.0)
    port = system.color_image_input_port()
    step_px = np.array([5.0, -3.0])  # per frame (5.8 px), within the gate
    port.FixValue(context, AbstractValue.Make(rgba_image(CENTRES)))
    simulator = Simulator(system, context)
    simulator.Initialize()
    for k in range(1, 5):
        moved = CENTRES + k * step_px
        port.FixValue(context, AbstractValue.Make(rgba_image(moved)))
        simulator.AdvanceTo(k * PERIOD_S + 1e-9)  # events at t_k run when t passes t_k
        features, found = outputs(system, context)
        assert found.all()
        np.testing.assert_allclose(features, moved, atol=0.1)
        assert system.extractor_state(context).time_s == pytest.approx(k * PERIOD_S)
    # Two steps (11.7 px) in one frame: beyond the 8 px gate from the last position, but
    # 1 step from the constant-velocity prediction, so the marks are still found.
    port.FixValue(context, AbstractValue.Make(rgba_image(CENTRES + 6 * step_px)))
    simulator.AdvanceTo(5 * PERIOD_S + 1e-9)
    assert outputs(system, context)[1].all()


def test_blob_outside_the_gate_is_not_taken():
    system, context = make(gate_px=5.0)
    shifted = CENTRES.copy()
    shifted[1] += [12.0, 0.0]  # mark 1's disk is 12 px from where it is expected
    system.color_image_input_port().FixValue(context, AbstractValue.Make(rgba_image(shifted)))
    Simulator(system, context).Initialize()
    features, found = outputs(system, context)
    assert found.tolist() == [1.0, 0.0, 1.0, 1.0] and np.all(np.isnan(features[1]))


def test_border_blob_rejected_unless_asked():
    at_border = CENTRES.copy()
    at_border[0] = [2.0, 40.0]  # cut by the left border
    for reject, expected in ((True, 0.0), (False, 1.0)):
        system, context = make(at_border, reject_border_blobs=reject)
        system.color_image_input_port().FixValue(
            context, AbstractValue.Make(rgba_image(at_border)))
        Simulator(system, context).Initialize()
        assert outputs(system, context)[1][0] == expected


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"initial_uv": np.zeros((3, 3))}, "initial_uv"),
        ({"initial_uv": [[1.0, np.nan]]}, "initial_uv"),
        ({"period_s": 0.0}, "period_s"),
        ({"threshold": 255.0}, "threshold"),
        ({"threshold": -1.0}, "threshold"),
        ({"min_area_px": 0.0}, "min_area_px"),
        ({"min_area_px": 10.0, "max_area_px": 5.0}, "max_area_px"),
        ({"gate_px": -1.0}, "gate_px"),
        ({"gate_px": np.inf}, "gate_px"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    arguments = {"initial_uv": CENTRES, "period_s": PERIOD_S, **kwargs}
    with pytest.raises(ValueError, match=match):
        FeatureExtractor(arguments.pop("initial_uv"), **arguments)
