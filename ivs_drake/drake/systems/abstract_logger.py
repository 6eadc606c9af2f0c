"""AbstractLogger: Drake's VectorLogSink for abstract values (a run's per-frame record).

Drake logs vector ports with :func:`pydrake.systems.primitives.LogVectorOutput`; the
ground truth of a frame (the true camera's View, the camera pose X_WC as a RigidTransform)
is abstract, so it is recorded by this system, at the same period (from t = 0).
"""

from __future__ import annotations

import copy

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem


class AbstractLogger(LeafSystem):
    """Records its input every ``period_s`` from t = 0 (the video rate).

    .. pydrake_system::

        name: AbstractLogger
        input_ports:
        - value

    - ``value``: abstract, of ``model_value``'s type (e.g. the camera pose X_WC as a
      RigidTransform in W, metres; the true camera's View). No outputs: ``times_s`` (s)
      and ``values`` hold the record, one entry a period.

    Args:
        model_value: a value of the input's type (its abstract model, e.g. RigidTransform()
            or None for a Python object).
        period_s: the sampling period (s).

    The record is kept by the system, not by a context: one simulator per diagram (as a
    servo run has); :meth:`clear` empties it.
    """

    def __init__(self, model_value, period_s: float):
        super().__init__()
        self._port = self.DeclareAbstractInputPort("value", AbstractValue.Make(model_value))
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._record)
        self.times_s: list[float] = []
        self.values: list = []

    def _record(self, context):
        self.times_s.append(context.get_time())
        self.values.append(copy.copy(self._port.Eval(context)))
        return EventStatus.Succeeded()

    def clear(self) -> None:
        self.times_s.clear()
        self.values.clear()
