# A target that is not the paper's: 14 marks on four plates at different depths and tilts, the
# input of benchmarks/bench_field_alone.py (stage one, the paper's potential field, alone).
# Built in the desired camera frame D (the camera at the origin, looking along +z): P1, the
# reference plate (marks 1-4, about 9 x 9 cm, tilted 13 deg), 0.5 m deep in the middle of the
# image; behind it P2 (marks 5-8, 0.72 m deep, around P1 from the image's top right down to
# its bottom and left), P3 (marks 9-11, 0.61 m, left and top) and P4 (marks 12-14, 0.66 m, a
# small plate at the top right), tilted 17-22 deg; plates =
# hull of the marks grown by 15 mm (core.raycast.plate_around_points). Marks 5-14 guarded
# against P1, as the paper guards its far marks. T: D's axes turned by -90.3 deg about the
# optical axis, the desired camera 0.5 m in front of T's origin (X_TD a look-at), so that the
# campaign sampler's look-at frames (image down along T's +y, roll 0) are about 90 deg from
# the desired camera about the optical axis.
# Initial pose: a look-at of the marks' centroid with roll 0, the sampler's own convention
# (ivs_drake.campaign.sampling), so that the sampler's draws lie around it; 90.6 deg from the
# desired camera in all, p_DC = (0.36, 0.18, -0.01) m. Chosen by a seeded random search (ideal
# camera, ray casting, no noise) over the plates' layout in the desired image and the initial
# eye, for: both images showing every mark whole and >= 33 px inside, every guarded mark
# >= 86 px (desired) and >= 51 px (initial) from P1's hull (nothing relaxed), plates seen at
# <= 50 deg from their normals; and stage one's three behaviours of the paper's Fig. 5-7.
# Measured (stage one, planner.max_step_growth 4):
#   none: fov_exit, mark 14 82.6 px outside the image;
#   visibility: occluded, P1 hides mark 11 (31.8 px inside P1's hull at worst), margin 17.6 px;
#   both: converged in 88 steps, margin 17.2 px, guarded marks >= 39.5 px from P1's hull,
#     nothing hidden, plates seen at <= 49 deg.
# Over 30 sampler poses (bench_field_alone.py defaults: radius 0.03 m, tilt 3 deg, roll
# +-10 deg, seed 0) each behaviour holds on every pose where the field reaches the goal:
# none 30 of 30; visibility 20 of the 20 it reaches (9 diverge: the camera backs away with a
# mark held in the visibility zone, 1 stalls); both 30 of 30. With roll +-25 deg, seed 1: 30,
# 25 of 25 (5 diverge), 30.
# Both images keep every guarded mark beyond xi + l from P1's hull: a mark nearer than xi in
# the initial image puts the occlusion wall there at its distance less relax_tolerance_px,
# and the wall rises with the distance from the start faster than the field moves the mark
# away, so that every step crosses it (local_minimum); one nearer than xi in the desired
# image keeps the goal inside a relaxed zone.
# Everything else (camera, planner values, control) is the paper scenario's; the arm's base
# is placed automatically (robot.X_WBase absent).
name: four_plates
description: 14 marks on four plates at different depths and tilts (not the paper's target)
target:
  reference_part: P1
  mark_radius_m: 0.005
  coplanarity_tol_m: 0.001
  parts:
  - name: P1
    normal_T: [0.20439831661920138, -0.10793252712757595, -0.9729192657929495]
    marks:
    - id: 1
      p_TM_m: [-0.0407219, -0.045501, -0.0043506]
    - id: 2
      p_TM_m: [-0.0289445, 0.0382012, -0.0111619]
    - id: 3
      p_TM_m: [0.0311236, 0.0311916, 0.0022353]
    - id: 4
      p_TM_m: [0.0421081, -0.050718, 0.0136298]
    plate_T_m:
    - [-0.0414077, 0.0547046, -0.0156111]
    - [0.0441734, 0.0447178, 0.0034763]
    - [0.059122, -0.0667516, 0.0189829]
    - [-0.0574641, -0.0594084, -0.006325]
  - name: P2
    normal_T: [0.2049075848354942, -0.30331044776679794, -0.9305996206491756]
    marks:
    - id: 5
      p_TM_m: [-0.1097393, -0.137536, 0.2216145]
    - id: 6
      p_TM_m: [0.0850977, -0.1655403, 0.2736429]
    - id: 7
      p_TM_m: [0.1564144, 0.0170632, 0.22983]
    - id: 8
      p_TM_m: [0.0249857, 0.1856681, 0.1459375]
    plate_T_m:
    - [0.021529, 0.2144936, 0.1357813]
    - [0.1729907, 0.0201891, 0.2324611]
    - [0.094243, -0.1814415, 0.2808393]
    - [-0.1300737, -0.1492, 0.2209388]
  - name: P3
    normal_T: [-0.19547065126659313, -0.26841396041325366, -0.9432630440914593]
    marks:
    - id: 9
      p_TM_m: [-0.0283775, 0.1666977, 0.0703135]
    - id: 10
      p_TM_m: [-0.1574076, 0.1146589, 0.1118603]
    - id: 11
      p_TM_m: [-0.1170969, -0.0190359, 0.1415509]
    plate_T_m:
    - [0.0015949, 0.1947078, 0.0561319]
    - [-0.1199382, -0.0597212, 0.153717]
    - [-0.1751582, 0.1234219, 0.1130451]
  - name: P4
    normal_T: [-0.12143487615120022, 0.271923623353632, -0.9546261644834457]
    marks:
    - id: 12
      p_TM_m: [-0.1395282, -0.0617756, 0.1630296]
    - id: 13
      p_TM_m: [-0.1463634, -0.0835231, 0.1577043]
    - id: 14
      p_TM_m: [-0.1675623, -0.1186402, 0.1503979]
    plate_T_m:
    - [-0.0683721, 0.1155773, 0.2044967]
    - [-0.1326604, -0.0889673, 0.1544104]
    - [-0.3320453, -0.4192579, 0.0856908]
camera: {fx_px: 800.0, fy_px: 800.0, cx_px: 320.0, cy_px: 240.0, skew_px: 0.0, width_px: 640, height_px: 480,
  period_s: 0.04}
poses:
  X_TD:
    look_at:
      eye_m: [0.0, 0.0, -0.5]
      target_m: [0.0, 0.0, 0.0]
      roll_deg: -90.29957975282623
  X_TC_initial:
    look_at:
      eye_m: [0.17968539613551054, -0.36343173069303036, -0.5137929847283739]
      target_m: [-0.04257229285714286, -0.009199242857142855, 0.11901671428571427]
      roll_deg: 0.0
d_star_estimate_m: 0.5
noise_px: 0.0
noise_seed: 0
planner:
  alpha_px: 40.0
  xi_px: 37.0
  l_px: 20.0
  gamma: 10000.0
  chi: 1000.0
  eps: 0.01
  max_steps: 5000
  divergence_factor: 3.0
  potentials: both
  guarded_pairs:
  - [5, P1]
  - [6, P1]
  - [7, P1]
  - [8, P1]
  - [9, P1]
  - [10, P1]
  - [11, P1]
  - [12, P1]
  - [13, P1]
  - [14, P1]
  stall: {window_steps: 20, fraction: 0.2}
  escape: {gain_factor: 10.0, steps: 20, max_attempts: 3}
control: {law: planned, lambda_per_s: 10.0, converged_error_px: 0.5, converged_hold_s: 1.0, timeout_s: 60.0}
robot:
  X_WT:
    translation_m: [0.0, 0.0, 0.2]
    thetau_rad: [3.141592653589793, 0.0, 0.0]
  damping: 0.05
  sigma_threshold: 0.05
  joint_limit_margin_rad: 0.1
vision: {threshold_gray: 128.0, min_area_px: 4.0, max_area_px: 20000.0, gate_px: 20.0}
