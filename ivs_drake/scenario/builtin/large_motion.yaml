# Canonical hard case: a large rotation, mostly about the optical axis, combined with a large
# translation. The target, camera, planner, control, robot and vision sections are
# paper.yaml's, except the arm's base placement and IK seed; the initial pose differs.
#
# Initial pose: core.pose.look_at in D from p_DC = (-0.06156, 0.48316, -0.07517) m (49.3 cm
# from D) to (-0.09362, 0.0021, 0.56264) m, then a roll of -2.149432440313261 rad about the
# optical axis: R_DC has theta*u = (24.3, 37.8, -117.1) deg, 125.5 deg in all, 117 of them
# about D's optical axis. Chosen by a seeded random search (/tmp, not in the repo; ideal
# camera, ray casting, no noise) over |p_DC| in 0.30-0.55 m and rotations > 100 deg with
# >= 60 % of theta*u along z, keeping initial images >= 45 px inside the border, >= 60 px
# from the guarded occlusions and plates within 65 deg of frontal, for: planned (both)
# converges, every classic IBVS law fails. 6 perturbed copies (3 mm, 0.6 deg of roll) gave
# the same outcomes. Measured (lambda 5 1/s, 25 Hz):
#   planned, both potentials: 339 steps, path 13.5 s, converged at 14.84 s (0.002 px RMS),
#     border margin >= 12.3 px, nothing hidden, mark 7 >= 39.3 px from P1's hull (xi = 37),
#     plates seen at <= 66.3 deg, tracking error <= 4.2 px.
#   ibvs-current: occluded at 0.16 s (P1 hides mark 7).
#   ibvs-desired: fov_exit at 0.04 s (mark 6); ibvs-mean: fov_exit at 0.04 s (mark 6).
#   pbvs: fov_exit at 0.04 s (mark 8).
#   Drake (kinematic UR5e, the placement below), planned: ideal mode converged at 14.84 s
#     (tracking <= 4.2 px), rendered mode at 14.64 s (0.02 px RMS, tracking <= 2.1 px);
#     pbvs, ideal mode: fov_exit at 0.20 s (mark 8).
name: large_motion
description: >-
  A 125 deg rotation (117 deg about the optical axis) with a 49 cm translation: classic
  IBVS leaves the image or lets P1 hide mark 7, the planned path keeps every mark visible.
target:
  reference_part: P1
  mark_radius_m: 0.005
  coplanarity_tol_m: 0.001
  parts:
    - name: P1
      normal_T: [0.207912050, 0.136132032, -0.968628231]
      marks:
        - {id: 1, p_TM_m: [-0.0489, -0.0382, -0.0158649]}
        - {id: 2, p_TM_m: [0.0489, -0.0411, 0.0047199]}
        - {id: 3, p_TM_m: [0.0489, 0.0382, 0.0158649]}
        - {id: 4, p_TM_m: [-0.0489, 0.0411, -0.0047199]}
      plate_T_m:
        - [0.0606378, -0.0533313, 0.0055204]
        - [-0.0606378, -0.0497352, -0.0200055]
        - [-0.0606378, 0.0533313, -0.0055204]
        - [0.0606378, 0.0497352, 0.0200055]
    - name: P2
      normal_T: [-0.172784879, -0.104601383, -0.979389573]
      marks:
        - {id: 5, p_TM_m: [-0.1694, -0.1243, 0.1894998]}
        - {id: 6, p_TM_m: [0.2148, 0.1343, 0.0940998]}
        - {id: 7, p_TM_m: [0.1028, 0.015, 0.1265998]}
        - {id: 8, p_TM_m: [-0.1595, 0.1393, 0.1595998]}
      plate_T_m:
        - [-0.190374, -0.157498, 0.1967455]
        - [-0.1784707, 0.1594406, 0.1607956]
        - [0.2602917, 0.1535794, 0.0840147]
        - [0.1149298, -0.001257, 0.1261965]
    - name: P3
      normal_T: [-0.6876829012456406, 0.4526132377467923, -0.5676561321352428]
      marks:
        - {id: 9, p_TM_m: [-0.0380775, 0.0891986, 0.0924029]}
        - {id: 10, p_TM_m: [0.0268513, 0.1387224, 0.0532326]}
        - {id: 11, p_TM_m: [-0.0111739, 0.153479, 0.1110639]}
      plate_T_m:
        - [-0.0665294, 0.0516608, 0.0969405]
        - [-0.014527, 0.1759094, 0.1330107]
        - [0.0589725, 0.1473861, 0.0212275]
camera:
  # Vision model (pixel centre = index + 0.5): a Drake CameraInfo takes these values as they are.
  fx_px: 800.0
  fy_px: 800.0
  cx_px: 320.0
  cy_px: 240.0
  skew_px: 0.0
  width_px: 640
  height_px: 480
  period_s: 0.04          # 25 Hz video
poses:
  X_TD:                   # desired camera in T: D's origin is at -centroid(P1) in D
    translation_m: [0.03, 0.01, -0.5000002]
    thetau_rad: [0.0, 0.0, 0.0]
  X_TC_initial:           # see the header
    translation_m: [-0.03156, 0.49316, -0.5751702]
    thetau_rad: [0.42342694789198065, 0.6591129980419393, -2.0445711132531668]
d_star_estimate_m: 0.5    # rough estimate; the true d* is 0.491913 m
noise_px: 0.0
noise_seed: 0
planner:
  alpha_px: 40.0          # visibility margin to the image border
  xi_px: 37.0             # d_min: occlusion distance to a part's hull
  l_px: 20.0              # influence width of the occlusion potential
  gamma: 1.0e+4           # visibility gain
  chi: 1.0e+3             # occlusion gain
  eps: 0.01               # step in Y units (d*-scaled metres and radians)
  max_steps: 5000
  divergence_factor: 3.0  # fail when |Y| > 3 |Y_i|
  potentials: both        # both | visibility | none (Fig. 7 | Fig. 6 | Fig. 5)
  guarded_pairs: [[5, P1], [6, P1], [7, P1], [8, P1], [9, P1], [10, P1], [11, P1]]
  stall:                  # docs/method.md sec. 9.7
    window_steps: 20
    fraction: 0.2
  escape:                 # paper sec. 2: raise gamma and chi for a few steps
    gain_factor: 10.0
    steps: 20
    max_attempts: 3
control:
  law: planned            # planned (sec. 5) | ibvs-current | ibvs-desired | ibvs-mean | pbvs
  lambda_per_s: 5.0
  converged_error_px: 0.5 # RMS over the marks
  converged_hold_s: 1.0
  timeout_s: 60.0
robot:                    # the Drake diagram: a UR5e (models/ur5e.urdf) on a 0.4 m pedestal
  # The target lies face up as in paper.yaml, but paper's base cannot reach this initial pose
  # (IK error 0.12 m). Base placement from the seeded grid search of
  # ivs_drake.drake.placement.place_base (coarse 0.1 m grid, then 0.05 m) along this
  # scenario's planned path: all 339 poses reached, every joint >= 1.19 rad from its limits,
  # the smallest singular value of J_C >= 0.177, elbow 0.22 m high, the arm >= 0.22 m from the
  # camera's lines of sight, largest joint step between planned poses 0.017 rad.
  X_WBase:
    translation_m: [-0.35, -0.3, 0.4]
    thetau_rad: [0.0, 0.0, 0.0]
  X_WT:
    translation_m: [0.0, 0.0, 0.2]
    thetau_rad: [3.141592653589793, 0.0, 0.0]
  q_seed_rad: [2.1093, -1.7221, 1.805, -1.0611, -1.2931, 1.4622]  # IK branch, initial pose
  damping: 0.05           # damped least squares of qdot = J_C^+ T_c
  sigma_threshold: 0.05   # damping starts below this singular value of J_C
  joint_limit_margin_rad: 0.1
vision:
  threshold_gray: 128.0   # marks render at 220-255, plates <= 40, background ~5
  min_area_px: 4.0
  max_area_px: 20000.0
  gate_px: 20.0           # largest jump of a mark from its predicted position, per frame
