"""The workcell in the Drake scene: the table and the obstacles of the scenario's section.

:func:`add_workcell` registers each of them on the plant's world body with three roles:
illustration (Meshcat and the replay draw it), perception (the cameras render it, so it
hides marks in the colour and the label image; label WORKCELL_LABEL) and proximity (the
run's collision watch and the planner's collision checker measure the arm against it).
Shapes are Drake's Box, Cylinder and Sphere, posed as :mod:`ivs_drake.core.obstacles`
describes them (a cylinder along its frame's z).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    GeometryInstance,
    MakePhongIllustrationProperties,
    ProximityProperties,
    Sphere,
)
from pydrake.math import RigidTransform

from ..core.obstacles import Primitive
from ..scenario.workcell_config import WorkcellConfig
from .target import MARK_LABEL_BASE, _instance

#: Render label of every workcell geometry (the plates' is MARK_LABEL_BASE - 1).
WORKCELL_LABEL = MARK_LABEL_BASE - 2
#: The table's colour (RGBA in [0, 1]): dark, as the plates (lit, it renders about twice
#: as bright: :data:`ivs_drake.scenario.workcell_config.RENDER_GAIN`).
TABLE_RGBA = (0.14, 0.14, 0.15, 1.0)


def drake_shape(primitive: Primitive):
    """The Drake shape of a core primitive (its half sizes doubled where Drake wants sides)."""
    h = primitive.half_m
    if primitive.shape == "box":
        return Box(*(2.0 * h))
    if primitive.shape == "cylinder":
        return Cylinder(h[0], 2.0 * h[2])
    return Sphere(h[0])


def add_workcell(plant, workcell: WorkcellConfig, *, perception: bool = True,
                 name_prefix: str = "workcell") -> dict:
    """Register the workcell's obstacles and table on ``plant``'s world body (not finalized,
    registered with a SceneGraph). perception False: illustration and proximity only (the
    planner's collision model, which renders nothing).

    Returns {name: GeometryId} of the proximity geometries, in
    :meth:`WorkcellConfig.names` order (the geometry is named ``name_prefix/NAME``).
    """
    world = plant.world_body()
    colours = [o.rgba for o in workcell.obstacles] + ([TABLE_RGBA] if workcell.table else [])
    ids = {}
    for primitive, rgba in zip(workcell.primitives(), colours, strict=True):
        X_WO, shape = RigidTransform(primitive.X_FO), drake_shape(primitive)
        name = f"{name_prefix}/{primitive.name}"
        if perception:
            instance = _instance(X_WO, shape, name, rgba, WORKCELL_LABEL)
        else:
            instance = GeometryInstance(X_WO, shape, name)
            instance.set_illustration_properties(MakePhongIllustrationProperties(
                np.array(rgba)))
        plant.RegisterVisualGeometry(world, instance)
        ids[primitive.name] = plant.RegisterCollisionGeometry(
            world, X_WO, shape, name, ProximityProperties())
    return ids

