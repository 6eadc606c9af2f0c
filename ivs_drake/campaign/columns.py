"""The columns of trials.csv, in order, each with its definition (summary.md's glossary).

Units are in the names; an empty cell is a quantity that does not exist for the row (no
plan for classic IBVS and PBVS, no frame when the loop never started, no arm, no sweep).
"""

from __future__ import annotations

#: The initial pose's columns (p_TC and theta*u of R_TC, in T).
POSE_COLUMNS = ("p_TC_x_m", "p_TC_y_m", "p_TC_z_m", "thetau_TC_x_rad", "thetau_TC_y_rad",
                "thetau_TC_z_rad")

#: Every column of trials.csv, in order, with its definition.
COLUMN_DEFINITIONS = {
    "trial": "index of the trial (0 .. trials - 1); with the seed it fixes the initial pose "
             "and the pixel noise, whatever process runs it",
    "controller": "the control law: planned (the planned image trajectories tracked by IBVS), "
                  "ibvs-current / ibvs-desired / ibvs-mean (classic IBVS to s*, interaction "
                  "matrix at the current, the desired or their mean), pbvs (position-based)",
    "sweep": "the robustness sweep of the row (empty without sweeps)",
    "level": "the sweep's level of the row (empty without sweeps)",
    "seed": "the campaign's seed",
    "noise_seed": "the scenario's pixel-noise seed of this trial",
    "mode": "ideal (exact projections) or rendered (Drake camera and OpenCV features)",
    "potentials": "the planner's repulsive potentials (planned law only)",
    "p_TC_x_m": "initial camera position p_TC, x (m, in the target frame T)",
    "p_TC_y_m": "initial camera position p_TC, y (m, in T)",
    "p_TC_z_m": "initial camera position p_TC, z (m, in T)",
    "thetau_TC_x_rad": "initial camera orientation R_TC as theta*u, x (rad, in T)",
    "thetau_TC_y_rad": "initial camera orientation R_TC as theta*u, y (rad, in T)",
    "thetau_TC_z_rad": "initial camera orientation R_TC as theta*u, z (rad, in T)",
    "offset_m": "drawn distance of the initial camera position to the scenario's (m)",
    "tilt_deg": "drawn angle of the optical axis to the direction of the marks' centroid (deg)",
    "roll_deg": "drawn rotation about the optical axis from the look-at frame (deg)",
    "initial_rotation_deg": "angle of R_DC = R_TD^T R_TC, the rotation from the initial to "
                            "the desired camera (deg)",
    "redraws": "candidate poses refused before the accepted one (empty: none accepted)",
    "redraw_reasons": "the kinds of those refusals with their counts, 'kind:count;...' "
                      "(the kinds of the redraws table)",
    "obstacles": "the obstacles drawn into the trial's workcell where they matter (--obstacles), "
                 "each one's placement: 'sight' (across a line of sight of the straight-line "
                 "camera path) or 'arm' (near the arm's straight-line joint path), "
                 "comma-separated (empty: none)",
    "status": "the run's outcome (converged is success; error: the trial crashed)",
    "success": "status converged, every mark visible in every frame, none ever hidden, every "
               "joint kept off its limits",
    "plan_status": "the planner's outcome (planned law only)",
    "plan_stage": "the stage whose path was planned: potential_field (stage one, the paper's "
                  "potential field) or global (the global stage, RRT-Connect); planned law only",
    "global_stage_ran": "True when stage one failed and the global stage ran (its path, or "
                        "stage one's kept when it found none better)",
    "stage_one_status": "stage one's plan status when the global stage's path was used",
    "reconstruction_chosen_by": "what chose the decomposition of the homography the plan "
                                "started from (unique, off-plane marks; for a planar target "
                                "images, arm, normal prior, either; at rest); planned law only",
    "final_error_px": "RMS over the marks of |s_j - s*_j| in the last frame (px)",
    "max_tracking_error_px": "largest |s_j(t) - s*_j(t)| to the planned trajectory at any "
                             "frame (px; planned law only)",
    "final_translation_error_m": "|p_TC - p_TD| at the last frame against the true desired "
                                 "pose (m)",
    "final_rotation_error_deg": "angle of R_TD^T R_TC at the last frame (deg)",
    "path_ratio": "camera path length (sum over frames of |p_TC(k+1) - p_TC(k)|, the camera "
                  "centre in T) over the straight line |p_TD - p_TC_initial|; 1 is a straight "
                  "path",
    "frames": "video frames logged",
    "frames_all_marks_visible": "frames where every mark is found, none is hidden (ground "
                                "truth) and every true projection is inside the image",
    "hidden_frames": "mark-frames hidden: the sum over the marks of the frames each was hidden",
    "fov_margin_px": "smallest distance of any mark's true projected centre to the image "
                     "border over the run (px; negative: outside)",
    "min_joint_limit_margin_rad": "smallest distance of any joint to its nearer limit over "
                                  "the run (rad; empty without an arm)",
    "wall_time_s": "wall time of the row: pose draw, set-up, plan and simulation (s)",
    "message": "the supervisor's message (one line)",
    "error": "the exception of a crashed trial, 'Type: first line' (empty otherwise)",
}
#: The columns of trials.csv, in order.
COLUMNS = tuple(COLUMN_DEFINITIONS)
#: Columns added since the first trials.csv files (a file without them cannot be resumed).
LATER_COLUMNS = ("initial_rotation_deg", "redraw_reasons", "plan_stage", "global_stage_ran",
                 "stage_one_status", "reconstruction_chosen_by", "obstacles")
