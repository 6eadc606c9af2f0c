"""FeatureExtractor: the marks' image centroids s (paper sec. 1) from the camera's colour image.

A thin LeafSystem around :func:`ivs_drake.core.features.extract_blobs` and
:class:`ivs_drake.core.features.MarkTracker`. Pixel convention: that of core.features (pixel
centre = index + 0.5), i.e. the vision intrinsics equal the Drake CameraInfo's
(:mod:`ivs_drake.drake.camera`).

Timing (no latency). The outputs are computed from the image rendered at the context's
time (direct feedthrough from ``color_image``) and the tracker memory kept in an abstract
state: the frame taken at t_k is matched with the prediction from the frames before it.
The computation is cached, so the image is rendered and processed once per frame. An
unrestricted update, at initialization and then every ``period_s`` from t = 0 (the video
rate), commits that frame's tracker to the state; a system sampling the features at t_k
(a zero-order hold, the planner's initialization) sees the frame of t_k. Between frames
the outputs hold the last committed frame (a sampled camera). The
initialization event and the periodic event at t = 0 see the same frame: the second is
skipped (a frame is committed once per distinct time).

Pixel noise (``noise_px`` > 0, a scenario's noise_px): a real camera's centroids are noisy,
so every blob centroid of frame k (:func:`ivs_drake.core.frames.frame_index`) gets the noise
of that frame, :func:`ivs_drake.core.pixel_noise.frame_noise`, in the
blobs' order, before the tracker matches them: the tracker and everything downstream see
the noisy measurement. A pure function of the image and the time, so a run is reproducible
for a seed.

Correspondence. ``initial_uv`` gives the marks' positions in the first image: in simulation
the operator's initial pointing-out of the marks (e.g. taken from the label image or from the
projected mark centres of the first frame); it fixes which blob is which mark. Afterwards the
tracker matches frame to frame with a constant-velocity prediction and a gate; a mark with no
blob within the gate is reported missing (NaN, found = 0), never guessed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ...core._checks import check_scalar
from ...core.features import Blobs, MarkTracker, extract_blobs
from ...core.frames import frame_index, is_frame_time
from ...core.pixel_noise import with_frame_noise


@dataclass(frozen=True)
class ExtractorState:
    """The abstract state: the tracker after the last frame, that frame's blobs and time
    (``time_s`` NaN and ``blobs`` None before the first frame). Never mutated in place."""

    tracker: MarkTracker
    blobs: Blobs | None
    time_s: float

    def __deepcopy__(self, memo) -> ExtractorState:
        # Immutable by contract: Drake's copies of the state and the cached output (Value
        # of a Python object clones by deepcopy) can share it.
        return self


class FeatureExtractor(LeafSystem):
    """Mark centroids from an RGBA image, tracked frame to frame (module docstring).

    .. pydrake_system::

        name: FeatureExtractor
        input_ports:
        - color_image
        output_ports:
        - measurement
        - features
        - found

    - ``color_image``: abstract ImageRgba8U, W x H pixels (e.g.
      RgbdSensor.color_image_output_port()).
    - ``measurement``: abstract :class:`ExtractorState` of the current frame (its blobs,
      for diagnostics, and the tracker after it).
    - ``features``: (2n,) s = [u0, v0, u1, v1, ...] pixels of the current frame (pixel
      centre = index + 0.5), NaN for the marks not found.
    - ``found``: (n,) 1.0 where mark k was found in that frame, else 0.0.

    Args:
        initial_uv: (n, 2) positions of the n marks in the first image, pixels (finite).
        period_s: frame period, seconds (> 0): the image is read every period_s from t = 0.
        threshold: grey level in [0, 255): pixels strictly brighter belong to marks.
        min_area_px, max_area_px: accepted region sizes, pixels (0 < min <= max).
        gate_px: largest distance from a mark's predicted position to its blob (> 0).
        reject_border_blobs: drop regions touching the image border (a mark cut by the
            border has a biased centroid): that mark is then reported missing.
        noise_px, noise_seed: the centroids' pixel noise (sigma per coordinate, >= 0) and
            its seed (>= 0): see the module docstring.
    """

    def __init__(self, initial_uv, *, period_s: float, threshold: float = 128.0,
                 min_area_px: float = 4.0, max_area_px: float = 20000.0,
                 gate_px: float = 20.0, reject_border_blobs: bool = True,
                 noise_px: float = 0.0, noise_seed: int = 0):
        super().__init__()
        tracker = MarkTracker(initial_uv, gate_px=gate_px)  # validates initial_uv and gate_px
        self._period_s = check_scalar(period_s, "period_s", 0.0, low_open=True)
        self._threshold = check_scalar(threshold, "threshold", 0.0, 255.0, high_open=True)
        self._min_area_px = check_scalar(min_area_px, "min_area_px", 0.0, low_open=True)
        self._max_area_px = check_scalar(max_area_px, "max_area_px", self._min_area_px)
        self._reject_border = bool(reject_border_blobs)
        self._noise_px = check_scalar(noise_px, "noise_px", 0.0)
        if int(noise_seed) != noise_seed or noise_seed < 0:
            raise ValueError(f"noise_seed must be an integer >= 0, got {noise_seed!r}")
        self._noise_seed = int(noise_seed)
        self._n = tracker.predicted_uv.shape[0]

        self._image_port = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U()))
        self._state_index = self.DeclareAbstractState(
            AbstractValue.Make(ExtractorState(tracker, None, float("nan"))))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._commit_frame)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period_s, 0.0, self._commit_frame)
        self._measurement_port = self.DeclareAbstractOutputPort(
            "measurement", lambda: AbstractValue.Make(ExtractorState(tracker, None, 0.0)),
            self._calc_measurement)
        self._features_port = self.DeclareVectorOutputPort(
            "features", 2 * self._n, self._calc_features)
        self._found_port = self.DeclareVectorOutputPort(
            "found", self._n, self._calc_found)

    # --- ports ---
    def color_image_input_port(self):
        return self._image_port

    def features_output_port(self):
        return self._features_port

    def found_output_port(self):
        return self._found_port

    def measurement_output_port(self):
        """Abstract ExtractorState of the current frame (tracker after it, blobs, time)."""
        return self._measurement_port

    @property
    def num_marks(self) -> int:
        return self._n

    def extractor_state(self, context) -> ExtractorState:
        """The stored :class:`ExtractorState` in this system's ``context``."""
        return context.get_abstract_state(int(self._state_index)).get_value()

    # --- event and outputs ---
    def _calc_measurement(self, context, output):
        previous, t = self.extractor_state(context), context.get_time()
        committed = not np.isnan(previous.time_s)
        if t == previous.time_s or (committed and not is_frame_time(t, self._period_s)):
            output.set_value(previous)  # this frame is committed, or between frames: held
            return
        image = self._image_port.Eval(context)
        blobs = extract_blobs(image.data, threshold=self._threshold,
                              min_area_px=self._min_area_px, max_area_px=self._max_area_px)
        uv = blobs.uv[~blobs.touches_border] if self._reject_border else blobs.uv
        uv = with_frame_noise(uv, self._noise_seed, frame_index(t, self._period_s),
                              self._noise_px)
        tracker = previous.tracker.copy()
        tracker.update(uv)
        output.set_value(ExtractorState(tracker, blobs, float(context.get_time())))

    def _commit_frame(self, context, state):
        state.get_mutable_abstract_state(int(self._state_index)).set_value(
            self._measurement_port.Eval(context))

    def _calc_features(self, context, output):
        output.SetFromVector(self._measurement_port.Eval(context).tracker.uv.reshape(-1))

    def _calc_found(self, context, output):
        output.SetFromVector(self._measurement_port.Eval(context).tracker.found.astype(float))
