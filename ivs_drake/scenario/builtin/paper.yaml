# The paper's experiment (Mezouar & Chaumette 2002, sec. 6, Fig. 5-7): the geometry of
# the prototype case of the project's design notes (docs/method.md sec. 8) converted to the target frame T, with plane P3
# turned and a new initial camera pose, so that in the closed loop the Fig. 7 path also keeps
# every plate facing the camera (the prototype's Fig. 7 path saw P3 from behind) and the initial
# image keeps every mark at least 25 px inside (a rendered disk is not cut by the border).
#
# Frame T: origin at the centroid of P1's marks, axes parallel to the desired camera frame D
# (so X_TD is a pure translation). Units: metres, radians, pixels, seconds.
# P1's marks are the prototype's (0.1 mm values) with z moved by < 0.04 mm onto the stated plane
# n* = (-0.207912, -0.136132, 0.968628), d* = 0.491913 m. P2's marks are the prototype's.
# P3's marks: the prototype's turned rigidly about their centroid; plate = hull of the marks grown
# by 20 mm in their plane (core.raycast.plate_around_points), normal from the marks.
# Normals: outward (toward the cameras). Plates grown by 12 mm (P1) and 20 mm (P2, P3),
# vertices counter-clockwise about normal_T.
#
# Initial pose: core.pose.look_at in D from p_DC = (-0.30304, 0.52378, 0.08752) m (the prototype's
# + (-0.3, -0.6, 1.8) cm) to the marks' centroid + (0.0254, 0.0580, 0.0234) m, then a roll of
# 74.77 deg about the optical axis (77.7 deg in all). Chosen by a seeded random search (ideal
# camera, ray casting, no noise) for the three behaviours below with margins. Measured (stage
# one's walls at the border margin and at xi; planner.max_step_growth 4, the default):
#   none (Fig. 5): the plan leaves the image (margin -61 px); the run ends fov_exit.
#   visibility (Fig. 6): plan margin >= 23 px; P1 hides mark 7 at 30 of its 81 planned poses
#     (its distance to P1's hull down to -13.2 px); the run ends occluded (mark 7).
#   both (Fig. 7): 141 steps (377 at a constant step), margin >= 22.1 px, mark 7 >= 40.2 px
#     from P1's hull, nothing hidden, plates seen at <= 72.5 deg from their normals; the run
#     converges with a tracking error <= 0.65 px; with 0.5 px pixel noise (seeds 0-4) it
#     tracks within 4.4 px but its error settles at 0.75-0.93 px RMS, above
#     control.converged_error_px (0.5 px): those runs end timeout.
#   classic IBVS (true depths): L desired leaves the image at once; L current and L mean
#     converge from this pose (the search found no pose where all three fail while the Fig. 7
#     path keeps every plate within 70 deg of frontal).
# All digits are kept: the figures above are sensitive to rounding the pose.
name: paper
description: >-
  Mezouar & Chaumette 2002, sec. 6: 11 marks on three planes, a distant initial pose
  (77.7 deg rotation); plain attraction leaves the image, visibility alone lets P1 hide
  mark 7, both potentials succeed.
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
    translation_m: [-0.2730418768751357, 0.5337804902178096, -0.41248482300212663]
    thetau_rad: [0.8340223175004495, 0.03344850780365558, 1.0695480542850075]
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
  lambda_per_s: 10.0      # 1/s. The d* estimate scales the feed-forward by d*_est / d*: with d*_est = d* / 2
                          # the tracking error reaches 20-35 px at 5 1/s (7 of 20 sweep trials leave the
                          # image), 16 px at 10 1/s (none do); docs/method.md sec. 9.9
  converged_error_px: 0.5 # RMS over the marks
  converged_hold_s: 1.0
  timeout_s: 60.0
robot:                    # the Drake diagram: a UR5e (models/ur5e.urdf) on a 0.3 m pedestal
  # The target lies face up (T's -z, toward the cameras, is the world's +z), so the desired
  # camera looks straight down. Placement from a seeded grid search over the base position
  # (ivs_drake.drake.placement.place_base): along the Fig. 7 plan every joint stays >= 0.8 rad
  # from its limits, the smallest singular value of J_C >= 0.14, the elbow up, and the arm
  # >= 0.22 m from the camera's lines of sight.
  X_WBase:
    translation_m: [-0.55, 0.1, 0.3]
    thetau_rad: [0.0, 0.0, 0.0]
  X_WT:
    translation_m: [0.0, 0.0, 0.2]
    thetau_rad: [3.141592653589793, 0.0, 0.0]
  q_seed_rad: [1.6841, -0.8826, 0.9152, -0.9514, -1.0822, -2.0644]  # IK branch, initial pose
  damping: 0.05           # damped least squares of qdot = J_C^+ T_c
  sigma_threshold: 0.05   # damping starts below this singular value of J_C
  joint_limit_margin_rad: 0.1
vision:
  threshold_gray: 128.0   # marks render at 220-255, plates <= 40, background ~5
  min_area_px: 4.0
  max_area_px: 20000.0
  gate_px: 20.0           # largest jump of a mark from its predicted position, per frame
