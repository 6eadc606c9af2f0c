"""Planar targets for the tests: every mark on one plate (a printed pattern).

Built from the paper scenario's data with the target and the poses replaced, so the camera,
the planner, the controller and the arm are the paper's. The ground truth is the geometry
given here: the plate is z = 0 in T, its outward normal -z (toward the cameras).
"""

from __future__ import annotations

import numpy as np

from ivs_drake.core.pose import look_at
from ivs_drake.core.rotation import thetau_from_rotation
from ivs_drake.scenario import load_scenario, scenario_from_dict


def pose_data(X_TC) -> dict:
    X_TC = np.asarray(X_TC, dtype=float)
    return {"translation_m": X_TC[:3, 3].tolist(),
            "thetau_rad": thetau_from_rotation(X_TC[:3, :3]).tolist()}


def planar_scenario(points_xy, *, half_m=0.09, eye_m=(-0.25, 0.35, -0.4), roll_deg=60.0,
                    name="planar", **sections):
    """A scenario whose marks (ids 1..n) lie at points_xy (n, 2) on the plate z = 0 of T
    (a square of half-side half_m), the desired camera 0.5 m above it looking straight
    down (R_TD = I), the initial camera at eye_m looking at T's origin, rolled by roll_deg.
    ``sections``: top-level fields to replace (e.g. reconstruction={...})."""
    data = load_scenario("paper").to_dict()
    h = half_m
    data.update(name=name, description="marks on one plate")
    data["target"] = {
        "reference_part": "P", "mark_radius_m": 0.005, "coplanarity_tol_m": 0.001,
        "parts": [{"name": "P", "normal_T": [0.0, 0.0, -1.0],
                   "marks": [{"id": i + 1, "p_TM_m": [float(x), float(y), 0.0]}
                             for i, (x, y) in enumerate(points_xy)],
                   "plate_T_m": [[-h, -h, 0.0], [-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0]]}]}
    data["planner"]["guarded_pairs"] = "auto"
    data["poses"]["X_TD"] = {"translation_m": [0.0, 0.0, -0.5], "thetau_rad": [0.0, 0.0, 0.0]}
    data["poses"]["X_TC_initial"] = pose_data(look_at(list(eye_m), [0.0, 0.0, 0.0],
                                                      roll_rad=np.radians(roll_deg)))
    data.update(sections)
    return scenario_from_dict(data, name)


SQUARE_4 = [(-0.06, -0.06), (0.06, -0.06), (0.06, 0.06), (-0.06, 0.06)]
GRID_3x3 = [(x, y) for y in (-0.06, 0.0, 0.06) for x in (-0.06, 0.0, 0.06)]
