# The paper's experiment (Mezouar & Chaumette 2002, sec. 6, Fig. 5-7), geometry of
# /work/shared/PAPER_CASE.md converted to the target frame T.
#
# Frame T: origin at the centroid of P1's marks, axes parallel to the desired camera frame D
# (so X_TD is a pure translation). Units: metres, radians, pixels, seconds.
# P1's marks are PAPER_CASE's (0.1 mm values) with z moved by < 0.04 mm onto the stated plane
# n* = (-0.207912, -0.136132, 0.968628), d* = 0.491913 m (they round back to the table).
# Normals: outward (toward the cameras); P2, P3 from an SVD fit of their marks (P2 residual
# 0.4 mm). Plates: convex hull of the marks grown in-plane (edges offset, mitered corners) by
# 12 mm for P1, 20 mm for P2 and P3; vertices counter-clockwise about normal_T.
name: paper
description: >-
  Mezouar & Chaumette 2002, sec. 6: 11 marks on three planes, a distant initial pose
  (82.7 deg rotation); plain attraction leaves the image, visibility alone lets P1 hide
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
      normal_T: [0.341740437, 0.664253216, -0.664816620]
      marks:
        - {id: 9, p_TM_m: [-0.0482, 0.1211, 0.0585998]}
        - {id: 10, p_TM_m: [0.0364, 0.1064, 0.0873998]}
        - {id: 11, p_TM_m: [-0.0106, 0.1539, 0.1106998]}
      plate_T_m:
        - [0.0773316, 0.0850534, 0.0871116]
        - [-0.0861931, 0.1134672, 0.0314436]
        - [-0.0135155, 0.1768669, 0.1321485]
camera:
  # Vision model, core.camera convention (a Drake CameraInfo needs cx + 0.5, cy + 0.5).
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
  X_TC_initial:           # p_DC = (-0.30, 0.53, 0.07) m, theta*u(R_DC) of PAPER_CASE
    translation_m: [-0.27, 0.54, -0.4300002]
    thetau_rad: [0.849052, -0.117362, 1.160727]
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
  stall:                  # METHOD sec. 9.7
    window_steps: 20
    fraction: 0.2
  escape:                 # paper sec. 2: raise gamma and chi for a few steps
    gain_factor: 10.0
    steps: 20
    max_attempts: 3
control:
  law: planned            # planned (sec. 5) | ibvs-current | ibvs-desired | ibvs-mean
  lambda_per_s: 5.0
  converged_error_px: 0.5 # RMS over the marks
  converged_hold_s: 1.0
  timeout_s: 60.0
