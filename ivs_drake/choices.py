"""The options of a run, shared by the Python API and the command line."""

#: The planner's repulsive potentials: both (the paper's Fig. 7), the visibility potential
#: only (Fig. 6), none: attraction only (Fig. 5).
POTENTIALS = ("both", "visibility", "none")

#: The control laws: the paper's tracking of the planned trajectories, and classic IBVS
#: to s* with the interaction matrix at the current features, at the desired ones, or
#: their mean (the baselines), and position-based servoing on the pose reconstructed from
#: s* and s at every frame (sec. 3.1; baseline, :func:`ivs_drake.core.control.pbvs_law`).
CONTROLLERS = ("planned", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs")

#: How the camera is simulated in the Drake diagram: rendered images and OpenCV feature
#: extraction, or the ideal camera (exact projections, ray-cast occlusion).
MODES = ("rendered", "ideal")

#: The planner's stages: "auto", the paper's potential field then, when it fails, the
#: global stage; "potential-field", the paper's method alone; "global", the global stage
#: alone (ivs_drake.planning).
PLANNERS = ("auto", "potential-field", "global")


def check_option(name: str, value, allowed):
    """``value`` if it is one of ``allowed``, else ValueError naming the option."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {tuple(allowed)}, got {value!r}")
    return value
