"""The worst violation of a path constraint along a densely checked path, and its sentence.

docs/method.md sec. 10.1. A constraint's slack (its raw value less its threshold, signed so
that > 0 is met; :class:`~.path_constraints.PathConstraints`) is computed at every sample of
the dense check; a failed constraint is described by its WORST sample (the smallest slack,
the one :attr:`~.constraint_params.PathCheck.margins` records), not by its first crossing: a
path that leaves the image by 60 px is told so, not that it first came within 9.7 px.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Violation(NamedTuple):
    """A constraint's worst violation along a path.

    Attributes:
        constraint: its name ("border", "occlusion", "depth", "facing").
        mark: 0-based index of the mark concerned (the guarded mark, for occlusion).
        part: 0-based index of the part whose hull it nears (occlusion), else -1.
        value: the raw value at the worst sample: px to the border (negative outside the
            image, -inf behind the camera), px to the part's hull (negative inside), the
            depth ratio rho, the view angle (rad).
        threshold: the threshold at that sample (nominal, or relaxed near the start or
            the goal), in the value's unit.
        slack: value less threshold, signed so that > 0 is met (<= 0 here): the
            constraint's margin along the path.
        where: the worst sample's position along the path, as a fraction of the densely
            checked samples (0: the start, 1: the goal).
        first: where the constraint is first violated, the same way.
    """

    constraint: str
    mark: int
    part: int
    value: float
    threshold: float
    slack: float
    where: float
    first: float

    @property
    def outside(self) -> bool:
        """The mark leaves the image (border), or enters the part's hull (occlusion)."""
        return self.constraint in ("border", "occlusion") and not self.value >= 0.0


def worst_violation(name: str, values, slack, marks, parts=None) -> Violation | None:
    """The worst violation of the constraint ``name``, or None when it is met everywhere.

    Args:
        values, slack: (N, elements) the raw values and slacks at the N dense samples.
        marks: (elements,) the mark of each element; parts: (elements,) the part of each
            element (occlusion) or None.
    """
    bad = slack <= 0
    if not bad.any():
        return None
    k, e = np.unravel_index(int(np.argmin(slack)), slack.shape)
    first = int(np.argmax(bad.any(axis=1)))
    span = max(len(slack) - 1, 1)
    value, s = float(values[k, e]), float(slack[k, e])
    threshold = value + s if name == "facing" else value - s
    return Violation(name, int(marks[e]), -1 if parts is None else int(parts[e]), value,
                     threshold, s, k / span, first / span)


def describe(v: Violation, mark_names=(), part_names=()) -> str:
    """One sentence: "border: mark 6 60.9 px outside the image (threshold 10.0 px inside)
    at 51 % of the path (worst; first below the threshold at 34 %)"."""
    mark = str(mark_names[v.mark]) if mark_names else f"#{v.mark}"
    if v.constraint == "border":
        what = ("behind the camera" if v.value == -np.inf else
                f"{-v.value:.1f} px outside the image" if v.outside else
                f"{v.value:.1f} px from the image border")
        limit = f"{v.threshold:.1f} px inside"
    elif v.constraint == "occlusion":
        part = str(part_names[v.part]) if part_names else f"part #{v.part}"
        what = ("behind the camera" if v.value == -np.inf else
                f"{-v.value:.1f} px inside {part}'s hull" if v.outside else
                f"{v.value:.1f} px from {part}'s hull")
        limit = f"{v.threshold:.1f} px outside it"
    elif v.constraint == "depth":
        what, limit = f"at rho = {v.value:.3f}", f"{v.threshold:.3f}"
    else:
        what = f"seen at {np.degrees(v.value):.1f} deg from its plane's normal"
        limit = f"{np.degrees(v.threshold):.1f} deg"
    limit = f" (threshold {limit})" if np.isfinite(v.threshold) else ""  # behind: no number
    return (f"{v.constraint}: mark {mark} {what}{limit} at "
            f"{100 * v.where:.0f} % of the path (worst; first past the threshold at "
            f"{100 * v.first:.0f} %)")
