# Canonical hard case: a rotation of 170 degrees about the optical axis (Chaumette 1998,
# "Potential problems of stability and convergence in image-based and position-based
# visual servoing"). The target, camera, planner, control, robot and vision sections are
# paper.yaml's; only the initial pose differs.
#
# Initial pose: the desired camera D rotated by 170 deg about its optical axis (R_DC =
# exp(-170 deg [z]_x)) and moved by p_DC = (-0.0276, 0.0124, -0.0129) m in D (3.3 cm, a
# little backwards). A pure rotation would make the scaled reconstruction degenerate (t = 0:
# n* and the depths cannot be measured; the planner returns reconstruction_failed), hence
# the small translation. The pose was picked by a seeded search (/tmp, not in the repo) over
# the sign of the roll and 2-5 cm translations, for the largest planned border margin among
# the poses where every classic law fails; 6 perturbed copies (2 mm, 1 deg) gave the same
# outcomes. Measured (ideal camera, no noise, lambda 5 1/s, 25 Hz):
#   planned, both potentials: 334 steps, path 13.3 s, converged at 14.28 s (0.001 px RMS),
#     border margin >= 12.2 px, nothing hidden, mark 7 >= 40.4 px from P1's hull, plates
#     seen at <= 67.2 deg, tracking error <= 0.45 px. The planned camera backs away from the
#     target (up to 21 cm) while it turns, so that the marks up to 300 px from the image
#     centre stay inside.
#   ibvs-current: the camera retreats along its optical axis (Chaumette 1998: first twist
#     v_z = -6.1 m/s) and runs away (diverged at 0.12 s, 1.95 m from the target).
#   ibvs-desired: fov_exit at 0.04 s (marks 5, 6, 8, 10, 11); ibvs-mean: fov_exit at 0.04 s.
#   pbvs: fov_exit at 0.04 s (mark 8): it turns in place, and the desired image's corner marks
#     (up to 300 px from the centre) sweep out of the 640 x 480 image.
#   Drake (kinematic UR5e, paper's placement), planned: ideal mode converged at 14.28 s
#     (tracking <= 0.45 px), rendered mode at 14.36 s (0.03 px RMS, tracking <= 0.8 px);
#     pbvs, ideal mode: fov_exit at 0.20 s (mark 8).
name: rotation170
description: >-
  170 deg rotation about the optical axis with a 3.3 cm translation: classic IBVS retreats
  (L current) or leaves the image, the planned path keeps every mark visible.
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
  X_TC_initial:           # X_TD @ X_DC, R_DC = 170 deg about -z_D, p_DC = (-27.6, 12.4, -12.9) mm
    translation_m: [0.0023999999999999994, 0.0224, -0.5129002]
    thetau_rad: [0.0, 0.0, -2.9670597283903604]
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
