"""Load the project's UR5e arm (``models/ur5e.urdf``) into a MultibodyPlant.

The repository's ``models/`` folder is installed as the package ``ivs_drake.models``
(pyproject.toml), so the URDF is found with ``importlib.resources`` wherever the package is:
an editable install, a wheel in site-packages.

The URDF is written from primitives with the published UR5e standard DH kinematics (see the
comment at its top); it needs no ``package://`` lookup, so loading works offline. Frames:
``base_link`` is DH frame 0, ``tool0`` the flange (DH frame 6), ``camera_link`` the camera
frame C (+z optical axis, +x image right, +y image down), 0.05 m along tool0's +z.

Collision geometry: every link's visual primitives are also its proximity shapes. Drake
filters the collisions of bodies joined by a joint and of bodies welded together
(wrist_3_link, tool0, camera_link); the URDF's ``drake:collision_filter_group`` elements
filter four more pairs of links, which cannot touch at any joint position (their gap is fixed
by the links' geometry; the URDF's header gives each bound). Any plant that parses the URDF
applies them (Drake's parser does); :func:`arm_collision_filters` lists them, for a collision
checker that needs them by name (e.g. ``SceneGraphCollisionChecker``'s
``SetCollisionFilteredBetween``).

Example::

    from pydrake.multibody.plant import MultibodyPlant
    plant = MultibodyPlant(time_step=0.0)
    arm = add_arm(plant)
    plant.Finalize()
    frame_C = camera_frame(plant, arm)
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import cache
from importlib.resources import as_file, files

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex

from ..core.pose import invert_pose
from .camera_jacobian import camera_jacobian, camera_pose
from .joint_path import joint_path
from .numeric_ik import solve_ik
from .transforms import as_rigid_transform

#: The arm's URDF: the resource ur5e.urdf of the package ivs_drake.models (the repository's
#: models/ folder); a pathlib.Path for an installed or editable package.
UR5E_URDF = files("ivs_drake.models") / "ur5e.urdf"

#: Joint names in the order of the arm's generalized positions q (DH joints 1-6).
UR5E_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)

BASE_FRAME = "base_link"
TOOL_FRAME = "tool0"
CAMERA_FRAME = "camera_link"


def add_arm(plant, X_WBase: RigidTransform | np.ndarray | None = None) -> ModelInstanceIndex:
    """Parse the UR5e into ``plant`` (not yet finalized) and weld base_link to the world.

    Args:
        plant: a MultibodyPlant before Finalize().
        X_WBase: pose of base_link (DH frame 0) in the world W, a RigidTransform or a
            (4, 4) array (ValueError if it is not a rigid transform); identity if None.

    Returns:
        The arm's model instance.
    """
    if plant.is_finalized():
        raise ValueError("plant must not be finalized before add_arm")
    if not UR5E_URDF.is_file():
        raise FileNotFoundError(f"arm model not found: {UR5E_URDF}")
    X_WBase = RigidTransform() if X_WBase is None else as_rigid_transform(X_WBase, "X_WBase")
    with as_file(UR5E_URDF) as path:
        (arm,) = Parser(plant).AddModels(str(path))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_FRAME, arm), X_WBase)
    return arm


#: The XML namespace of Drake's URDF extensions (drake:collision_filter_group, ...).
DRAKE_XMLNS = "http://drake.mit.edu"


@cache
def arm_collision_filters() -> frozenset[tuple[str, str]]:
    """The pairs of the arm's links (link names, the one nearer the base first) whose
    collisions the URDF filters, beyond Drake's own filters of the bodies joined by a joint
    or welded together: read from its ``drake:collision_filter_group`` elements (a group
    ignoring a group filters every pair of a member of one with a member of the other, a
    group ignoring itself every pair of its members)."""
    root = ET.fromstring(UR5E_URDF.read_text())
    tag = f"{{{DRAKE_XMLNS}}}"
    links = [link.get("name") for link in root.iter("link")]  # base first, chain order
    groups = {group.get("name"): group for group in root.iter(f"{tag}collision_filter_group")}
    members = {name: [member.get("link") for member in group.iter(f"{tag}member")]
               for name, group in groups.items()}
    pairs = set()
    for name, group in groups.items():
        for ignored in group.iter(f"{tag}ignored_collision_filter_group"):
            for a in members[name]:
                pairs.update(tuple(sorted((a, b), key=links.index))
                             for b in members[ignored.get("name")] if b != a)
    return frozenset(pairs)


def camera_frame(plant, arm: ModelInstanceIndex) -> Frame:
    """The camera frame C (``camera_link``) of the arm ``arm`` in ``plant``."""
    return plant.GetFrameByName(CAMERA_FRAME, arm)


def tool_frame(plant, arm: ModelInstanceIndex) -> Frame:
    """The flange frame ``tool0`` (DH frame 6) of the arm ``arm`` in ``plant``."""
    return plant.GetFrameByName(TOOL_FRAME, arm)


class ArmKinematics:
    """The arm alone on a plant of its own, its base welded at X_WBase in W: the camera
    frame C's forward and inverse kinematics, for the set-up of a run (joint paths, IK of
    the initial and desired poses) and the base placement search.

    Attributes: X_WBase (RigidTransform, identity if None), plant (finalized, continuous),
    arm (model instance), context (the plant's, left at the last q asked for), frame_C. Positions q (6,) in UR5E_JOINTS order, rad.
    """

    def __init__(self, X_WBase: RigidTransform | None = None):
        self.X_WBase = RigidTransform() if X_WBase is None else as_rigid_transform(X_WBase,
                                                                                  "X_WBase")
        self.plant = MultibodyPlant(time_step=0.0)
        self.arm = add_arm(self.plant, self.X_WBase)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.frame_C = camera_frame(self.plant, self.arm)

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_min, q_max) (6,) the joints' position limits, rad."""
        return self.plant.GetPositionLowerLimits(), self.plant.GetPositionUpperLimits()

    def camera_pose(self, q) -> np.ndarray:
        """X_WC (4, 4) at the joint positions q."""
        self.plant.SetPositions(self.context, q)
        return camera_pose(self.plant, self.context, self.frame_C)

    def displacement(self, q_D, q_C) -> np.ndarray:
        """X_DC (4, 4): the camera frame at the joints q_C (6,) in the camera frame at q_D
        (6,), by forward kinematics through the camera mount (the arm's own measure of a
        camera displacement, e.g. from the taught pose D to the first pose C)."""
        return invert_pose(self.camera_pose(q_D)) @ self.camera_pose(q_C)

    def jacobian(self, q) -> np.ndarray:
        """J_C (6, 6) at q: the camera twist [v; w] in C per joint velocity."""
        self.plant.SetPositions(self.context, q)
        return camera_jacobian(self.plant, self.context, self.frame_C)

    def body_origins(self, q, names) -> np.ndarray:
        """(len(names), 3) the origins in W of the arm's bodies ``names`` at q."""
        self.plant.SetPositions(self.context, q)
        return np.array([self.plant.EvalBodyPoseInWorld(
            self.context, self.plant.GetBodyByName(name, self.arm)).translation()
            for name in names])

    def ik(self, X_WC, q_seed, *, tol_m, tol_rad, max_iters, **options):
        """(q, ok, PoseError) putting C at X_WC (:func:`~.numeric_ik.solve_ik`)."""
        return solve_ik(self.plant, self.context, self.frame_C, X_WC, q_seed, tol_m=tol_m,
                        tol_rad=tol_rad, max_iters=max_iters, **options)

    def path(self, X_WC_path, q_start, **options):
        """(q_path, status, message) following X_WC_path (N, 4, 4)
        (:func:`~.joint_path.joint_path`, same options)."""
        return joint_path(self.plant, self.context, self.frame_C, X_WC_path, q_start,
                          **options)
