"""The target object: dark plates carrying white disk marks.

:func:`add_target` registers, on the plant's world body, one dark plate per part of the
scenario's target (a thin prism of the exact plate polygon) and one white disk per mark,
each with its own RenderLabel so that the label image gives per-mark ground truth
(robot links get their body index as label). Each plate's prism is also registered with the
proximity role (Drake's signed-distance queries support a Convex against the arm's
cylinders and box), so that the arm or the camera sweeping through a plate is a collision
(:mod:`.systems.clearance_monitor`); the marks' disks, inside the plate's outline and at
most ``mark_proud_m`` in front of it, have none. Geometry (model data, not tunables), in the
part's frame:

- the visible (front) face of mark k's disk lies in its part's plane, centred on the
  scenario's mark centre p_TM[k] (so a pinhole projection of p_TM[k] is the centre of the
  visible face); the disk (a Cylinder, radius ``target.mark_radius_m``, axis along the
  part's outward normal) is ``mark_thickness_m`` thick, going back into the plate;
- the plate's front face is ``mark_proud_m`` behind the marks' faces (so the disks stand
  out of it, with no depth fighting), and the plate is ``plate_thickness_m`` thick.

Labels: mark k (0-based, in the scenario's mark-id order) gets RenderLabel(mark_label_base + k);
every plate gets RenderLabel(plate_label) (default ``mark_label_base - 1``). Robot links keep
Drake's default labels (their body indices), so keep ``plate_label`` above the body count.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    Convex,
    Cylinder,
    GeometryInstance,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    RenderLabel,
    Rgba,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

from ..core._checks import check_positive_scalar
from ..scenario import Scenario
from .transforms import as_rigid_transform

#: Render label of mark 0 (mark k gets MARK_LABEL_BASE + k).
MARK_LABEL_BASE = 100
#: Marks: white; plates: dark grey (RGBA in [0, 1]).
MARK_RGBA = (1.0, 1.0, 1.0, 1.0)
PLATE_RGBA = (0.1, 0.1, 0.1, 1.0)
#: Thickness of a mark's disk (metres), measured from its visible face back into the plate.
MARK_THICKNESS_M = 1e-3
#: How far the marks' faces stand in front of the plate's front face (metres).
MARK_PROUD_M = 2e-4
#: Thickness of a plate (metres), behind its front face.
PLATE_THICKNESS_M = 4e-3
#: Friction of the plates' proximity geometry (static, dynamic), as Drake's parser gives the
#: arm's links by default: used only if the dynamic arm touches a plate.
PLATE_FRICTION = (1.0, 1.0)


def _instance(X_WG, shape, name: str, rgba, label: int) -> GeometryInstance:
    """A GeometryInstance with illustration and perception roles (phong diffuse, label)."""
    instance = GeometryInstance(X_WG, shape, name)
    instance.set_illustration_properties(MakePhongIllustrationProperties(np.array(rgba)))
    perception = PerceptionProperties()
    perception.AddProperty("phong", "diffuse", Rgba(*rgba))
    perception.AddProperty("label", "id", RenderLabel(label))
    instance.set_perception_properties(perception)
    return instance


def plate_prism_vertices(vertices_T, normal_T, *, front_offset_m: float,
                         thickness_m: float) -> np.ndarray:
    """(2m, 3) corners in T of the prism of a plate polygon: front face ``front_offset_m``
    behind the polygon's plane (along -normal_T), back face ``thickness_m`` further."""
    vertices_T = np.asarray(vertices_T, dtype=float)
    normal_T = np.asarray(normal_T, dtype=float)
    if not thickness_m > 0 or not front_offset_m >= 0:
        raise ValueError(f"need thickness_m > 0 and front_offset_m >= 0, got {thickness_m}, "
                         f"{front_offset_m}")
    front = vertices_T - front_offset_m * normal_T
    return np.vstack([front, front - thickness_m * normal_T])


def add_target(
    plant,
    scenario: Scenario,
    X_WT,
    mark_label_base: int = MARK_LABEL_BASE,
    *,
    plate_label: int | None = None,
    mark_rgba=MARK_RGBA,
    plate_rgba=PLATE_RGBA,
    mark_thickness_m: float = MARK_THICKNESS_M,
    mark_proud_m: float = MARK_PROUD_M,
    plate_thickness_m: float = PLATE_THICKNESS_M,
    name_prefix: str = "target",
) -> dict:
    """Register the scenario's target on ``plant``'s world body: plates and marks with the
    illustration and perception roles, the plates with the proximity role too.

    Args:
        plant: a MultibodyPlant, not finalized, registered as a SceneGraph source
            (AddMultibodyPlantSceneGraph or plant.RegisterAsSourceForSceneGraph).
        scenario: gives the parts' plates (``plates()``), mark centres ``p_TM()`` and
            ``target.mark_radius_m``, all in the target frame T.
        X_WT: pose of T in the world (RigidTransform or (4, 4) array).
        mark_label_base: mark k (0-based, mark-id order) gets RenderLabel(mark_label_base + k).
        plate_label: the plates' RenderLabel; default mark_label_base - 1.
        mark_rgba, plate_rgba, mark_thickness_m, mark_proud_m, plate_thickness_m: geometry
            (module docstring and constants).
        name_prefix: prefix of the geometry names (unique per plant).

    Returns:
        dict with ``mark_labels`` (n,) ints, ``plate_label`` int, ``mark_geometry_ids`` and
        ``plate_geometry_ids`` (lists of GeometryId, visual), ``plate_collision_ids`` (list of
        GeometryId, proximity: named ``<name_prefix>/<part>_plate`` like the visual),
        ``X_WT`` (RigidTransform) and ``X_WM``
        (list of n RigidTransform: frame of each mark's visible face, origin at its centre,
        +z the part's outward normal, in W).
    """
    if plant.is_finalized():
        raise ValueError("plant must not be finalized before add_target")
    if not plant.geometry_source_is_registered():
        raise ValueError("plant must be registered as a SceneGraph source before add_target")
    X_WT = as_rigid_transform(X_WT, "X_WT")
    mark_labels, plate_label = _render_labels(len(scenario.mark_ids()), mark_label_base,
                                              plate_label)
    for name, value in (("mark_thickness_m", mark_thickness_m), ("mark_proud_m", mark_proud_m),
                        ("plate_thickness_m", plate_thickness_m)):
        check_positive_scalar(value, name)
    if mark_proud_m >= mark_thickness_m:
        raise ValueError("mark_proud_m must be < mark_thickness_m (the disk goes into the plate)")
    plate_ids, collision_ids = _add_plates(plant, scenario, X_WT, plate_rgba, plate_label,
                                           mark_proud_m, plate_thickness_m, name_prefix)
    mark_ids, X_WM = _add_marks(plant, scenario, X_WT, mark_rgba, mark_labels,
                                mark_thickness_m, name_prefix)
    return {
        "mark_labels": np.array(mark_labels),
        "plate_label": plate_label,
        "mark_geometry_ids": mark_ids,
        "plate_geometry_ids": plate_ids,
        "plate_collision_ids": collision_ids,
        "X_WT": X_WT,
        "X_WM": X_WM,
    }


def _render_labels(n: int, mark_label_base: int, plate_label) -> tuple[list[int], int]:
    """The n marks' render labels (mark_label_base + k) and the plates' (default
    mark_label_base - 1), checked: within Drake's unreserved labels, the plates' not a
    mark's. ValueError otherwise."""
    plate_label = mark_label_base - 1 if plate_label is None else int(plate_label)
    mark_labels = [int(mark_label_base) + k for k in range(n)]
    max_label = int(RenderLabel.kMaxUnreserved)  # labels above it are reserved by Drake
    if not (0 <= mark_labels[0] and mark_labels[-1] < max_label):
        raise ValueError(f"mark_label_base {mark_label_base}: labels {mark_labels[0]}.."
                         f"{mark_labels[-1]} out of [0, {max_label})")
    if plate_label in mark_labels or not 0 <= plate_label < max_label:
        raise ValueError(f"plate_label {plate_label} clashes with the mark labels or is out "
                         f"of [0, {max_label})")
    return mark_labels, plate_label


def _add_plates(plant, scenario: Scenario, X_WT: RigidTransform, rgba, label: int,
                front_offset_m: float, thickness_m: float, name_prefix: str):
    """Each part's plate on the world body: a convex prism (:func:`plate_prism_vertices`)
    registered for illustration and perception and for proximity, both named
    ``<name_prefix>/<part>_plate``. Returns (visual GeometryIds, collision GeometryIds)."""
    world = plant.world_body()
    plate_ids, collision_ids = [], []
    for (vertices_T, normal_T), part in zip(scenario.plates(), scenario.part_names()):
        corners_T = plate_prism_vertices(vertices_T, normal_T, front_offset_m=front_offset_m,
                                         thickness_m=thickness_m)
        shape = Convex(corners_T.T.copy(), f"{name_prefix}_{part}_plate")
        name = f"{name_prefix}/{part}_plate"
        plate_ids.append(plant.RegisterVisualGeometry(world, _instance(
            X_WT, shape, name, rgba, label)))
        collision_ids.append(plant.RegisterCollisionGeometry(
            world, X_WT, shape, name, CoulombFriction(*PLATE_FRICTION)))
    return plate_ids, collision_ids


def _add_marks(plant, scenario: Scenario, X_WT: RigidTransform, rgba, labels: list[int],
               thickness_m: float, name_prefix: str):
    """Each mark on the world body: a disk (radius target.mark_radius_m, thickness_m) whose
    visible face is centred on p_TM, its normal the part's, named
    ``<name_prefix>/mark_<id>``. Returns (visual GeometryIds, X_WM: n RigidTransform of the
    visible faces, +z the outward normal, in W)."""
    world = plant.world_body()
    normals_T = np.array([normal for _, normal in scenario.plates()])
    disk = Cylinder(scenario.target.mark_radius_m, thickness_m)
    mark_ids, X_WM = [], []
    for k, (mark_id, p_TM, part) in enumerate(
            zip(scenario.mark_ids(), scenario.p_TM(), scenario.mark_part_index())):
        R_TM = RotationMatrix.MakeFromOneVector(normals_T[part], 2)
        X_WM.append(X_WT @ RigidTransform(R_TM, p_TM))
        # The cylinder's frame is at its centre, half a thickness behind the visible face.
        X_WG = X_WM[-1] @ RigidTransform([0.0, 0.0, -thickness_m / 2])
        mark_ids.append(plant.RegisterVisualGeometry(world, _instance(
            X_WG, disk, f"{name_prefix}/mark_{mark_id}", rgba, labels[k])))
    return mark_ids, X_WM
