"""The data of the path constraints (:mod:`.path_constraints`): their names, which the
planner's potentials make active, their thresholds (:class:`ConstraintParams`, from the
scenario's planner section) and a path's verdict (:class:`PathCheck`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import check_positive_scalar

#: The constraints, in the order of :attr:`PathCheck.margins`.
CONSTRAINTS = ("border", "occlusion", "depth", "facing")
#: Active constraints per set of potentials (see the module docstring).
ACTIVE_BY_POTENTIALS = {"none": ("depth",), "visibility": ("border", "depth"),
                        "both": CONSTRAINTS}


@dataclass(frozen=True)
class ConstraintParams:
    """Thresholds of the path constraints (from the scenario's planner section).

    Attributes:
        width_px, height_px: the image [0, width] x [0, height].
        border_margin_px: hard margin of every mark to the image border (pixels).
        xi_px: the paper's d_min: guarded marks stay this far from their part's hull.
        min_depth_ratio: smallest rho = Z / d* of a mark (> 0: in front of the camera).
        max_view_angle_rad: largest angle between a part's normal and a mark's line of sight.
        guarded_pairs: 0-based (mark, part) pairs; part_points: per part, its marks.
        active: the names (from CONSTRAINTS) that are enforced.
        relax_distance: Y distance over which a relaxed start or goal threshold returns to
            the nominal one (> 0).
        relax_tolerance_px, relax_tolerance_rad: a relaxed threshold sits this far below the
            start's or goal's own value (pixels for border and occlusion, radians for facing;
            for depth, half of min_depth_ratio).
        check_step_px: largest motion of any mark between two checked samples of a path.
        mark_names, part_names: for messages (e.g. "7", "P1").
    """

    width_px: float
    height_px: float
    border_margin_px: float
    xi_px: float
    min_depth_ratio: float
    max_view_angle_rad: float
    guarded_pairs: tuple
    part_points: tuple
    active: tuple = CONSTRAINTS
    relax_distance: float = 0.2
    relax_tolerance_px: float = 1.0
    relax_tolerance_rad: float = 0.02
    check_step_px: float = 1.0
    mark_names: tuple = ()
    part_names: tuple = ()

    def __post_init__(self):
        for name in ("width_px", "height_px", "min_depth_ratio", "max_view_angle_rad",
                     "relax_distance", "check_step_px"):
            check_positive_scalar(getattr(self, name), name)
        for name in ("border_margin_px", "xi_px", "relax_tolerance_px", "relax_tolerance_rad"):
            check_positive_scalar(getattr(self, name), name, allow_zero=True)
        if not self.max_view_angle_rad <= np.pi / 2:
            raise ValueError("max_view_angle_rad must be <= pi/2 (a plate seen from its front)")
        unknown = set(self.active) - set(CONSTRAINTS)
        if unknown:
            raise ValueError(f"active: unknown constraints {sorted(unknown)}")


@dataclass(frozen=True)
class PathCheck:
    """The verdict on a path checked densely.

    Attributes:
        ok: every active constraint met at every sample.
        margins: per constraint (CONSTRAINTS), the smallest slack over the path: pixels for
            border and occlusion (distance minus threshold), the depth ratio minus its
            threshold, radians for facing (threshold minus view angle); None if not enforced
            or empty (no guarded pair, no plane).
        smallest: per constraint, the smallest raw value over the path (border margin px,
            occlusion distance px, rho, largest view angle rad), enforced or not; None if
            empty.
        violation: '' or, of the active constraints the path fails, the one it fails first
            along the path, described by its WORST violation (:mod:`.violations`): "occlusion:
            mark 7 8.0 px inside P1's hull (threshold 37.0 px outside it) at 47 % of the path
            (worst; first past the threshold at 38 %)".
        samples: number of configurations checked.
        violations: per constraint (CONSTRAINTS), enforced or not, its worst violation
            described ('' for none): how the path is judged whatever the potentials.
        worst: per constraint, its worst :class:`~.violations.Violation` (None: met); the
            slack of each is that constraint's entry of ``margins`` when enforced.
        violated: the name of the constraint ``violation`` speaks of ('' for none).
    """

    ok: bool
    margins: dict
    smallest: dict
    violation: str
    samples: int
    violations: dict = None
    worst: dict = None
    violated: str = ""

    def first_violated(self) -> str:
        """The name of the constraint :meth:`first_violation` speaks of ('' for none)."""
        return self.violated or next((n for n, v in (self.violations or {}).items() if v), "")

    def first_violation(self) -> str:
        """The violation of the first constraint failed ('' for none), the active ones first."""
        name = self.first_violated()
        return self.violations[name] if name else ""
