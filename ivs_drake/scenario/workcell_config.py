"""The scenario's ``workcell`` section: a table and obstacles around the arm and the target.

Everything here is in the world frame W of the robot section (without an arm, W is the
target frame T). The obstacles are part of the scene the cameras render (they hide marks
in the images and in the label image), of the ground truth (a mark behind one is hidden,
:class:`ivs_drake.servo.true_camera.TrueCamera`), of the collision geometry the run
watches, and of what the planner knows of the cell (docs/workcell.md): a robot knows its
cell's fixtures, never the target's geometry.

Example::

    workcell:
      table: {top_z_m: 0.0}
      obstacles:
        - {name: post, shape: cylinder, radius_m: 0.02, length_m: 0.4,
           X_WO: {translation_m: [0.1, -0.3, 0.2], thetau_rad: [0, 0, 0]}}
        - {name: crate, shape: box, size_m: [0.1, 0.1, 0.1],
           X_WO: {translation_m: [-0.3, 0.3, 0.05], thetau_rad: [0, 0, 0.5]}}
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core._checks import in_range
from ..core.obstacles import Primitive
from .typed_yaml import FieldError, short
from .types import Pose, Vec3

#: The largest size of an obstacle or the table (m): a workcell, not a building.
MAX_SIZE_M = 20.0
#: How much brighter than its diffuse colour a surface facing the scene's lights renders
#: (measured: the 0.1 grey plates render at about 0.18, a 0.3 grey at about 0.6).
RENDER_GAIN = 2.0
#: The largest clearance and sight margin (m).
MAX_MARGIN_M = 0.5
#: The target's plates are checked against the obstacles at this many steps along each
#: side and from the centre out (:meth:`WorkcellConfig.check_clear_of_target`).
PLATE_SAMPLES = 10


def _check_size(value, field: str) -> None:
    """FieldError "FIELD: must be in (0, MAX_SIZE_M] m" (:func:`ivs_drake.core._checks.in_range`)."""
    if not in_range(value, 0, MAX_SIZE_M, low_open=True):
        raise FieldError(field, f"must be in (0, {MAX_SIZE_M:g}] m, got {short(value)}")


@dataclass(frozen=True)
class TableConfig:
    """A table: a box whose top face is the plane z = top_z_m of W.

    center_xy_m: the top's centre (x, y) in W (m); size_xy_m: its sides along W's x and y
    (m); thickness_m: the box's height below the top (m).
    """

    top_z_m: float = 0.0
    center_xy_m: tuple[float, float] = (0.0, 0.0)
    size_xy_m: tuple[float, float] = (1.6, 1.2)
    thickness_m: float = 0.05

    def __post_init__(self):
        for k, side in enumerate(self.size_xy_m):
            _check_size(side, ("size_xy_m", k))
        _check_size(self.thickness_m, "thickness_m")
        for name in ("top_z_m",):
            if abs(getattr(self, name)) > MAX_SIZE_M:
                raise FieldError(name, f"must be within {MAX_SIZE_M:g} m of W's origin")

    def primitive(self) -> Primitive:
        X_WO = np.eye(4)
        X_WO[:3, 3] = (*self.center_xy_m, self.top_z_m - 0.5 * self.thickness_m)
        return Primitive.box("table", X_WO, (*self.size_xy_m, self.thickness_m))


@dataclass(frozen=True)
class ObstacleConfig:
    """One obstacle: a box (size_m: its sides along O's x, y, z), a cylinder (radius_m,
    length_m along O's z) or a sphere (radius_m), centred on the origin of its frame O,
    whose pose in W is X_WO. rgba: its colour in the images and in Meshcat (a colour a
    mark's white would not be mistaken for: the extractor thresholds brightness,
    vision.threshold_gray, and the scene's lights render a colour up to RENDER_GAIN times
    brighter)."""

    name: str
    shape: Literal["box", "cylinder", "sphere"]
    X_WO: Pose
    size_m: Vec3 | None = None
    radius_m: float | None = None
    length_m: float | None = None
    rgba: tuple[float, float, float, float] = (0.22, 0.16, 0.10, 1.0)

    def __post_init__(self):
        if not self.name or not self.name.isprintable():
            raise FieldError("name", f"must be a printable, non-empty name, got {short(self.name)}")
        needs = {"box": ("size_m",), "cylinder": ("radius_m", "length_m"),
                 "sphere": ("radius_m",)}[self.shape]
        for field in ("size_m", "radius_m", "length_m"):
            given = getattr(self, field) is not None
            if field in needs and not given:
                raise FieldError(field, f"missing required key (a {self.shape} needs "
                                 f"{', '.join(needs)})")
            if given and field not in needs:
                raise FieldError(field, f"is not a field of a {self.shape} (it takes "
                                 f"{', '.join(needs)})")
        for field in needs:
            value = getattr(self, field)
            for k, side in enumerate(value if field == "size_m" else (value,)):
                _check_size(side, (field, k) if field == "size_m" else field)
        if not all(0.0 <= c <= 1.0 for c in self.rgba):
            raise FieldError("rgba", f"must be 4 numbers in [0, 1], got {short(self.rgba)}")
        if abs(self.X_WO.p()).max() > MAX_SIZE_M:
            raise FieldError(("X_WO", "translation_m"), f"must be within {MAX_SIZE_M:g} m of "
                             "W's origin")

    def primitive(self) -> Primitive:
        X_WO = self.X_WO.X()
        if self.shape == "box":
            return Primitive.box(self.name, X_WO, self.size_m)
        if self.shape == "cylinder":
            return Primitive.cylinder(self.name, X_WO, self.radius_m, self.length_m)
        return Primitive.sphere(self.name, X_WO, self.radius_m)


@dataclass(frozen=True)
class WorkcellConfig:
    """The table (None: none) and the obstacles (names unique, none named "table").

    planning_clearance_m: the smallest distance the planner keeps between the arm (links
    and camera) and the workcell, and between the arm's own links (m): a plan must clear
    the cell by more than the run's collision clearance (robot.collision_clearance_m),
    as the arm lags a plan a little. sight_margin_m: how far a planned line of sight from
    the camera to a mark must pass from every obstacle (m). d_star_tolerance: how far off
    (a fraction, in [0, 1)) the d* the arm measures may be (the camera displacement its
    joints give between the taught and the first readings, over the reconstruction's
    |t| = |p_DC| / d*): the lines of sight are checked over that window of d*
    (:meth:`ivs_drake.drake.workcell_check.WorkcellCheck.d_star_window`).
    """

    table: TableConfig | None = None
    obstacles: tuple[ObstacleConfig, ...] = ()
    planning_clearance_m: float = 0.02
    sight_margin_m: float = 0.005
    d_star_tolerance: float = 0.1

    def __post_init__(self):
        seen = {}
        for k, obstacle in enumerate(self.obstacles):
            if obstacle.name == "table" or obstacle.name in seen:
                other = "the table" if obstacle.name == "table" else \
                    f"obstacles[{seen[obstacle.name]}]"
                raise FieldError(("obstacles", k, "name"), f"{short(obstacle.name)} is the "
                                 f"name of {other}")
            seen[obstacle.name] = k
        if not (math.isfinite(self.d_star_tolerance) and 0 <= self.d_star_tolerance < 1):
            raise FieldError("d_star_tolerance", f"must be in [0, 1), got "
                             f"{short(self.d_star_tolerance)}")
        for name in ("planning_clearance_m", "sight_margin_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 <= value <= MAX_MARGIN_M):
                raise FieldError(name, f"must be in [0, {MAX_MARGIN_M:g}] m, got {short(value)}")

    @property
    def empty(self) -> bool:
        return self.table is None and not self.obstacles

    def names(self) -> list[str]:
        """The obstacles' names, then "table" when there is one (the order of
        :meth:`primitives`)."""
        return [o.name for o in self.obstacles] + (["table"] if self.table else [])

    def primitives(self, X_FW=None) -> list[Primitive]:
        """The obstacles, then the table, as core primitives (:meth:`names`'s order) in W,
        or in a frame F given its pose X_FW (4, 4) of W (e.g. X_TW: in the target frame)."""
        primitives = [o.primitive() for o in self.obstacles] + (
            [self.table.primitive()] if self.table else [])
        return primitives if X_FW is None else [p.moved(X_FW) for p in primitives]

    def check_clear_of_target(self, scenario) -> None:
        """FieldError ("workcell...") when an obstacle intersects the scenario's target (its
        plates, sampled every PLATE_SAMPLES-th of a side, and its marks) or the table's top
        is above any of it."""
        if self.empty:
            return
        points = [scenario.p_TM()]
        for vertices, _ in scenario.plates():
            centre = vertices.mean(axis=0)
            edge = np.concatenate([vertices + f * (np.roll(vertices, -1, axis=0) - vertices)
                                   for f in np.linspace(0.0, 1.0, PLATE_SAMPLES + 1)])
            points += [centre + f * (edge - centre) for f in np.linspace(0.0, 1.0,
                                                                         PLATE_SAMPLES + 1)]
        X_WT = scenario.X_WT()
        p_W = np.concatenate(points) @ X_WT[:3, :3].T + X_WT[:3, 3]
        try:
            self._check_clear_of(p_W, "the target")
        except FieldError as error:
            raise FieldError(("workcell", *error.path), error.message) from None

    def _check_clear_of(self, p_W, what: str) -> None:
        """FieldError when a point of p_W (k, 3) lies in an obstacle or under the table's
        top; ``what`` names the points in the message."""
        for k, obstacle in enumerate(self.obstacles):
            inside = obstacle.primitive().contains(p_W)
            if inside.any():
                raise FieldError(("obstacles", k), f"{short(obstacle.name)} intersects {what} "
                                 f"(at {np.round(p_W[np.argmax(inside)], 4).tolist()} m in W)")
        if self.table is not None and (p_W[:, 2] < self.table.top_z_m).any():
            low = float(p_W[:, 2].min())
            raise FieldError(("table", "top_z_m"), f"the table's top ({self.table.top_z_m:g} m) "
                             f"is above part of {what} (down to z = {low:.4g} m in W)")
