"""ClearanceMonitor: how close the arm and its camera come to anything, every frame.

It asks the SceneGraph for the signed distance of every unfiltered pair of proximity
geometries (``QueryObject.ComputeSignedDistancePairwiseClosestPoints``) and keeps the
smallest over the pairs that involve a watched body (the arm's links and camera body):
arm against arm (the pairs Drake and the URDF do not filter, :mod:`.arm`), arm against the
target's plates (:mod:`.target`) and against anything else given the proximity role. The
run ends with the status ``collision`` when it falls below robot.collision_clearance_m
(:meth:`ivs_drake.servo.supervisor.Supervisor.check`). Geometry fixed to the world (the
plates, a workcell's obstacles) is never paired with itself, nor with base_link, which
add_arm welds to the world: Drake filters the bodies of one welded group.

Drake's signed-distance query supports every pair of shapes used here (the arm's cylinders
and box, the plates' convex prisms): the distance is > 0 between separated shapes, <= 0 when
they touch or overlap (minus the penetration depth).
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import NamedTuple

from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem

#: Pairs farther apart than this are not computed (Drake's broad phase culls them; each
#: pair within range costs a narrow-phase query): the smallest distance is +inf when no
#: watched pair comes this close (metres).
CLEARANCE_RANGE_M = 0.1


class Clearance(NamedTuple):
    """The closest watched pair of a frame: its signed distance (m; +inf when no pair is
    within range), the watched geometry's name first, then the other's ("" when none).
    A geometry is named by its body (e.g. ``camera_link``), or, fixed to the world, by its
    own name (e.g. ``target/P2_plate``)."""

    distance_m: float
    name_A: str
    name_B: str


#: The Clearance of a frame where no watched pair is within range.
NO_CONTACT = Clearance(math.inf, "", "")


class ClearanceMonitor(LeafSystem):
    """The smallest signed distance between a watched body and any other geometry.

    .. pydrake_system::

        name: ClearanceMonitor
        input_ports:
        - geometry_query
        output_ports:
        - clearance
        - min_clearance

    - ``geometry_query``: abstract QueryObject (the SceneGraph's query output port).
    - ``clearance``: abstract :class:`Clearance` of the closest watched pair (signed
      distance in metres, +inf when none is within max_distance_m; the two geometries'
      names).
    - ``min_clearance``: (1,) that signed distance, metres.

    Args:
        plant: the finalized MultibodyPlant registered with the SceneGraph whose query
            port feeds ``geometry_query``.
        model_instances: the watched bodies are those of these model instances (the arm).
        max_distance_m: CLEARANCE_RANGE_M by default (> 0).

    One query per evaluation of the context (``min_clearance`` reads ``clearance``, which
    Drake caches).
    """

    def __init__(self, plant, model_instances, *, max_distance_m: float = CLEARANCE_RANGE_M):
        super().__init__()
        if not max_distance_m > 0:
            raise ValueError(f"max_distance_m must be > 0, got {max_distance_m}")
        self._plant, self._max_distance_m = plant, float(max_distance_m)
        self._watched = {
            geometry: plant.get_body(body).name()
            for instance in model_instances for body in plant.GetBodyIndices(instance)
            for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body))}
        self._names = dict(self._watched)  # every geometry met so far -> its name
        self._query = self.DeclareAbstractInputPort("geometry_query",
                                                    AbstractValue.Make(QueryObject()))
        self._clearance = self.DeclareAbstractOutputPort(
            "clearance", lambda: AbstractValue.Make(NO_CONTACT), self._calc,
            {self.input_port_ticket(self._query.get_index())})
        self.DeclareVectorOutputPort("min_clearance", 1, self._calc_distance)

    @property
    def watched_geometries(self) -> dict:
        """GeometryId -> body name of every watched proximity geometry."""
        return dict(self._watched)

    def _calc(self, context, value) -> None:
        query, watched = self._query.Eval(context), self._watched
        best = min((pair for pair in query.ComputeSignedDistancePairwiseClosestPoints(
            self._max_distance_m) if pair.id_A in watched or pair.id_B in watched),
            key=attrgetter("distance"), default=None)
        if best is None:
            value.set_value(NO_CONTACT)
            return
        id_A, id_B = best.id_A, best.id_B
        if id_A not in self._watched:
            id_A, id_B = id_B, id_A
        if id_B not in self._names:
            self._names[id_B] = self._name(query.inspector(), id_B)
        value.set_value(Clearance(float(best.distance), self._names[id_A], self._names[id_B]))

    def _name(self, inspector, geometry) -> str:
        """A geometry's body name, or its own name when it is fixed to the world."""
        body = self._plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
        if body is None or body.index() == self._plant.world_body().index():
            return inspector.GetName(geometry)
        return body.name()

    def _calc_distance(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._clearance.Eval(context).distance_m)
