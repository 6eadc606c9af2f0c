"""Poses given to the Drake layer as RigidTransform or (4, 4) arrays, checked once."""

from __future__ import annotations

from pydrake.math import RigidTransform

from ..core._checks import as_finite_array, check_rigid_poses


def as_rigid_transform(X, name: str) -> RigidTransform:
    """``X`` (RigidTransform or (4, 4) array) as a RigidTransform; ValueError naming ``name``
    if it is not finite, its rotation block not a rotation, or its last row not
    [0, 0, 0, 1]."""
    if isinstance(X, RigidTransform):
        return X
    X = as_finite_array(X, name, (4, 4))
    check_rigid_poses(X, name)
    return RigidTransform(X)
