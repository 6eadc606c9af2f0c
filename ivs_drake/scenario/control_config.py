"""The scenario's control section: the IBVS law's gain, convergence test and timeout."""

from __future__ import annotations

from dataclasses import dataclass

from ..core.laws import law_spec
from .typed_yaml import FieldError
from .types import check_positive

MAX_TIMEOUT_S = 3600.0  # control.timeout_s
MAX_CONVERGED_FRACTION = 0.05  # control.converged_error_px, of the smaller image side
MAX_GAIN_PERIODS = 2.0  # control.lambda_per_s * camera.period_s: the sampled loop's stability


@dataclass(frozen=True)
class ControlConfig:
    """IBVS control (docs/method.md sec. 7): gain, convergence test (RMS error held), timeout.

    lambda_per_s: below MAX_GAIN_PERIODS / camera.period_s (50 1/s at 25 Hz): the command
    is held a frame, so the error goes e -> (1 - lambda period_s) e a frame, which diverges
    beyond. converged_error_px: at most MAX_CONVERGED_FRACTION (5 %) of the smaller image
    side. (Both against the camera: :func:`.consistency.check_control`.) converged_hold_s <
    timeout_s (the run could never converge); timeout_s <= MAX_TIMEOUT_S (an hour: a stalled
    run ends).

    law: "planned" tracks the planned trajectory (sec. 5); "ibvs-current", "ibvs-desired",
    "ibvs-mean" are classic IBVS to s* with L at the current features, the desired ones or
    their mean; "pbvs": position-based servoing from the same scaled reconstruction (the
    baselines); or a law registered by a plugin (:mod:`ivs_drake.core.laws`, loaded before
    the scenario). A run has diverged when the camera is farther from the
    target's origin than divergence_factor times its initial distance.

    Defaults (paper.yaml's): lambda_per_s 10 1/s, converged_error_px 0.5 px held
    converged_hold_s 1 s, timeout_s 60 s, law "planned", divergence_factor 3.
    """

    lambda_per_s: float = 10.0
    converged_error_px: float = 0.5
    converged_hold_s: float = 1.0
    timeout_s: float = 60.0
    law: str = "planned"
    divergence_factor: float = 3.0

    def __post_init__(self):
        try:
            law_spec(self.law)
        except ValueError as error:
            raise FieldError("law", str(error).removeprefix("controller ")) from None
        check_positive(self, "lambda_per_s", "converged_error_px", "timeout_s")
        if not self.divergence_factor > 1:
            raise FieldError("divergence_factor", f"must be > 1, got {self.divergence_factor}")
        if self.converged_hold_s < 0:
            raise FieldError("converged_hold_s", f"must be >= 0, got {self.converged_hold_s}")
        if self.timeout_s > MAX_TIMEOUT_S:
            raise FieldError("timeout_s", f"must be <= {MAX_TIMEOUT_S:g} s, got {self.timeout_s}")
        if self.converged_hold_s >= self.timeout_s:
            raise FieldError("converged_hold_s", f"must be < timeout_s ({self.timeout_s} s), "
                             f"got {self.converged_hold_s}")
