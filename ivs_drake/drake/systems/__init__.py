"""The LeafSystems of the servo diagram, one a module, each thin around the numerical core.

- :mod:`.image_trajectory_source`: :class:`ImageTrajectorySource`, the planned s*(t);
- :mod:`.feature_extractor`: :class:`FeatureExtractor`, the marks' centroids in the image;
- :mod:`.ideal_camera`: :class:`IdealCamera`, the true camera's exact view from the joints;
- :mod:`.ibvs_controller`: :class:`IbvsController`, the servo law and the joint command;
- :mod:`.clearance_monitor`: :class:`ClearanceMonitor`, the arm's closest approach;
- :mod:`.label_visibility`: :class:`LabelVisibility`, how much of each mark is rendered;
- :mod:`.abstract_logger`: :class:`AbstractLogger`, a per-frame record of an abstract port.

Each class docstring lists its ports in Drake's ``pydrake_system`` form, with what each
carries (shape, frame, units). The diagram that wires them is :mod:`ivs_drake.drake.diagram`.
"""

from .abstract_logger import AbstractLogger
from .clearance_monitor import CLEARANCE_RANGE_M, NO_CONTACT, Clearance, ClearanceMonitor
from .feature_extractor import ExtractorState, FeatureExtractor
from .ibvs_controller import IbvsController, JointCommandParams
from .ideal_camera import IdealCamera
from .image_trajectory_source import ImageTrajectorySource
from .label_visibility import LabelVisibility

__all__ = ["CLEARANCE_RANGE_M", "NO_CONTACT", "AbstractLogger", "Clearance", "ClearanceMonitor",
           "ExtractorState", "FeatureExtractor", "IbvsController", "IdealCamera",
           "ImageTrajectorySource", "JointCommandParams", "LabelVisibility"]
