"""Robustness sweeps: every trial of a campaign at several error levels.

A level is a set of scenario overrides (:func:`ivs_drake.scenario.with_overrides`) applied
to the campaign's scenario before the trials are drawn. Fair denominators: a trial is an
experiment a lab could start, every mark whole in the TRUE camera's first image at that
level; and the levels of one sweep are compared on the same trials. So the initial poses of
a sweep are drawn valid for the true camera of EVERY level of that sweep
(:func:`judging_truths`, :mod:`.sampling`): trial i is the same pose and noise seed at every
level of a sweep, with every controller. A sweep whose levels change no true camera (dstar,
noise) replays the campaign's poses without a sweep; the intrinsics and mount sweeps may
redraw some (a pose whose first image a longer focal length, a moved principal point or a
mount error cuts is refused at every level of that sweep). The kinds (CLI ``--sweep KIND``):

- ``intrinsics``: the true camera's focal lengths times truth.focal_scale in {0.9, 0.95,
  1.0, 1.05, 1.1} (principal point exact), then its principal point offset by
  truth.principal_point_offset_px in {(+10, 0), (-10, 0), (0, +10), (0, -10)} px (focal
  exact). The method keeps the model intrinsics.
- ``dstar``: the method's d_star_estimate_m times {0.5, 0.75, 1, 1.5, 2}.
- ``noise``: noise_px in {0, 0.5, 1} (on s and on s*), with control.converged_error_px
  raised to max(the scenario's, 3 * noise_px): independent noise of sigma on both s and s*
  floors the RMS error near sqrt(2) sigma (1.4 sigma), so a 0.5 px test could never pass
  at 1 px of noise.
- ``mount``: the true camera frame C' relative to the nominal one (truth.mount_offset_m,
  truth.mount_thetau_rad, in C): none; 1 cm along x; 1 cm along z (the optical axis);
  1 degree about x; 1 degree about y; 1 cm along x with 1 degree about y.

Judging rule: every level is judged as the nominal run is (success: converged within the
scenario's control.converged_error_px, every mark visible in every frame, nothing hidden,
the joints off their limits), with one exception, the noise levels, whose threshold is
raised as above because the noise itself floors the error. summary.md gives per level the
successes and the dominant failure status (:func:`.summary.summarize_sweeps`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..scenario import Scenario, TruthConfig, with_overrides

#: The sweep kinds, in the order their tables are written.
SWEEPS = ("intrinsics", "dstar", "noise", "mount")
FOCAL_SCALES = (0.9, 0.95, 1.0, 1.05, 1.1)
PRINCIPAL_POINT_OFFSETS_PX = ((10.0, 0.0), (-10.0, 0.0), (0.0, 10.0), (0.0, -10.0))
D_STAR_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0)
NOISE_LEVELS_PX = (0.0, 0.5, 1.0)
#: Converged threshold with noise: max(the scenario's, NOISE_THRESHOLD_FACTOR * noise_px).
NOISE_THRESHOLD_FACTOR = 3.0
MOUNT_OFFSET_M, MOUNT_ANGLE_RAD = 0.01, math.radians(1.0)


@dataclass(frozen=True)
class Level:
    """One level of a sweep: sweep (a kind of SWEEPS), label (unique in its sweep, e.g.
    "focal x0.9") and overrides ((dotted field, value) pairs for with_overrides)."""

    sweep: str
    label: str
    overrides: tuple[tuple[str, object], ...]

    def apply(self, scenario: Scenario) -> Scenario:
        """The scenario at this level (validated by the loader)."""
        return with_overrides(scenario, **dict(self.overrides))

    def to_dict(self) -> dict:
        return {"sweep": self.sweep, "label": self.label, "overrides": dict(self.overrides)}


def check_sweeps(sweeps) -> list[str]:
    """The sweep kinds as a list: names or comma lists (e.g. ["dstar,noise", "mount"]);
    ValueError when one is unknown or repeated, or none is given."""
    names = [name.strip() for item in ([sweeps] if isinstance(sweeps, str) else sweeps)
             for name in str(item).split(",") if name.strip()]
    unknown = [name for name in names if name not in SWEEPS]
    if unknown or not names or len(set(names)) != len(names):
        what = f"unknown {unknown}" if unknown else "empty or repeated names"
        raise ValueError(f"sweep: {what}; choose from {', '.join(SWEEPS)}")
    return names


def sweep_levels(scenario: Scenario, sweeps) -> list[Level]:
    """The levels of the given sweep kinds (see the module docstring), in order."""
    levels = []
    for kind in check_sweeps(sweeps):
        levels += _LEVELS[kind](scenario)
    return levels


def judging_truths(scenario: Scenario, levels) -> list[tuple[TruthConfig, ...]]:
    """Per level of ``levels`` (:func:`sweep_levels`), the true cameras its trials' first
    images are judged with: the truths (scenario.truth at each level, without repeats) of
    every level of the same sweep (module docstring: fair denominators)."""
    truths = {}
    for level in levels:
        truths.setdefault(level.sweep, {})[level.apply(scenario).truth] = None
    return [tuple(truths[level.sweep]) for level in levels]


def _intrinsics(scenario: Scenario) -> list[Level]:
    levels = [Level("intrinsics", f"focal x{scale:g}", (("truth.focal_scale", scale),))
              for scale in FOCAL_SCALES]
    return levels + [Level("intrinsics", f"pp {du:+g},{dv:+g} px",
                           (("truth.principal_point_offset_px", [du, dv]),))
                     for du, dv in PRINCIPAL_POINT_OFFSETS_PX]


def _dstar(scenario: Scenario) -> list[Level]:
    d_est = scenario.d_star_estimate_m
    return [Level("dstar", f"d* x{factor:g}", (("d_star_estimate_m", factor * d_est),))
            for factor in D_STAR_FACTORS]


def _noise(scenario: Scenario) -> list[Level]:
    threshold = scenario.control.converged_error_px
    return [Level("noise", f"{noise:g} px", (
        ("noise_px", noise),
        ("control.converged_error_px", max(threshold, NOISE_THRESHOLD_FACTOR * noise))))
        for noise in NOISE_LEVELS_PX]


def _mount(scenario: Scenario) -> list[Level]:
    d, a = MOUNT_OFFSET_M, MOUNT_ANGLE_RAD
    cases = (("none", (0, 0, 0), (0, 0, 0)), ("1 cm x", (d, 0, 0), (0, 0, 0)),
             ("1 cm z", (0, 0, d), (0, 0, 0)), ("1 deg about x", (0, 0, 0), (a, 0, 0)),
             ("1 deg about y", (0, 0, 0), (0, a, 0)),
             ("1 cm x + 1 deg about y", (d, 0, 0), (0, a, 0)))
    return [Level("mount", label, (("truth.mount_offset_m", [float(x) for x in offset]),
                                   ("truth.mount_thetau_rad", [float(x) for x in thetau])))
            for label, offset, thetau in cases]


_LEVELS = {"intrinsics": _intrinsics, "dstar": _dstar, "noise": _noise, "mount": _mount}
