# A target that is not the paper's: 14 marks on four plates at different heights and tilts,
# the input of benchmarks/bench_field_alone.py (stage one alone, off the paper's target).
# Built in a frame G with the desired camera at (0, 0, -0.5) m looking along +z: P1 (the
# reference plate, 4 marks, 9 x 8 cm) at z = 0 tilted 6 / -10 deg about x / y; P2 (4 marks)
# at (-0.13, -0.04, 0.16) m tilted -8 / 15 deg; P3 (3 marks) at (0.14, 0.03, 0.13) m tilted
# 10 / -20 deg; P4 (3 marks) at (0, 0.1, 0.07) m tilted -25 / 5 deg; plates = hull of the marks
# grown by 15 mm (core.raycast.plate_around_points). T = G turned by 75 deg about z, so that the
# campaign sampler's look-at frames (image down along T's +y) are rolled by about 75 deg from
# the desired camera. Marks 5-14 guarded against P1, as the paper guards its far marks.
# Initial pose: look_at from R_TG (-0.495, 0.424, -0.508) m to R_TG (0.02, -0.003, 0.053) m,
# roll 19.3 deg (a seeded random search for the three behaviours of the paper's Fig. 5-7).
# Everything else (camera, planner values, control, robot) is the paper scenario's.
name: four_plates
description: 14 marks on four plates at different heights and tilts (not the paper's target)
target:
  reference_part: P1
  mark_radius_m: 0.005
  coplanarity_tol_m: 0.001
  parts:
  - name: P1
    normal_T:
    - 0.056014060142214904
    - -0.1947531369937828
    - -0.9792515717104899
    marks:
    - id: 1
      p_TM_m:
      - 0.0500823
      - 0.0332081
      - -0.0037396
    - id: 2
      p_TM_m:
      - 0.0271463
      - -0.0523903
      - 0.0119722
    - id: 3
      p_TM_m:
      - -0.0500823
      - -0.0332081
      - 0.0037396
    - id: 4
      p_TM_m:
      - -0.0271463
      - 0.0523903
      - -0.0119722
    plate_T_m:
    - - 0.0683854
      - 0.0438778
      - -0.0048147
    - - 0.037804
      - -0.0702533
      - 0.0161344
    - - -0.0683854
      - -0.0438778
      - 0.0048147
    - - -0.037804
      - 0.0702533
      - -0.0161344
  - name: P2
    normal_T:
    - -0.06739988336665677
    - 0.28583527540491876
    - -0.9559055659720553
    marks:
    - id: 5
      p_TM_m:
      - 0.077937
      - -0.0932522
      - 0.1676161
    - id: 6
      p_TM_m:
      - 0.0601147
      - -0.198028
      - 0.1375427
    - id: 7
      p_TM_m:
      - -0.0582965
      - -0.1808062
      - 0.1510414
    - id: 8
      p_TM_m:
      - -0.0404741
      - -0.0760305
      - 0.1811148
    plate_T_m:
    - - -0.0528043
      - -0.0596558
      - 0.1868805
    - - 0.0951081
      - -0.0811682
      - 0.1700187
    - - 0.0724448
      - -0.2144026
      - 0.1317769
    - - -0.0754676
      - -0.1928901
      - 0.1486387
  - name: P3
    normal_T:
    - 0.07907060202582944
    - -0.3746493741757083
    - -0.923788767156769
    marks:
    - id: 9
      p_TM_m:
      - 0.0846476
      - 0.1654553
      - 0.1275149
    - id: 10
      p_TM_m:
      - -0.0048816
      - 0.0976928
      - 0.1473333
    - id: 11
      p_TM_m:
      - -0.05314
      - 0.1839549
      - 0.1082185
    plate_T_m:
    - - 0.1202899
      - 0.1747851
      - 0.1267819
    - - -0.0099422
      - 0.0762155
      - 0.1556104
    - - -0.0801404
      - 0.2016953
      - 0.0987127
  - name: P4
    normal_T:
    - -0.38539897794545935
    - 0.1934364632044802
    - -0.9022471737287611
    marks:
    - id: 12
      p_TM_m:
      - -0.0678444
      - 0.0806382
      - 0.0694595
    - id: 13
      p_TM_m:
      - -0.098759
      - -0.0347366
      - 0.0579291
    - id: 14
      p_TM_m:
      - -0.1143137
      - 0.02979
      - 0.0784076
    plate_T_m:
    - - -0.0402598
      - 0.1310524
      - 0.0684851
    - - -0.099762
      - -0.091013
      - 0.0462922
    - - -0.1297006
      - 0.0331834
      - 0.0857076
camera:
  fx_px: 800.0
  fy_px: 800.0
  cx_px: 320.0
  cy_px: 240.0
  skew_px: 0.0
  width_px: 640
  height_px: 480
  period_s: 0.04
poses:
  X_TD:
    translation_m:
    - 0.0
    - 0.0
    - -0.5
    thetau_rad:
    - 0.0
    - 0.0
    - 1.3089969389957472
  X_TC_initial:
    translation_m:
    - -0.5376679776723127
    - -0.36839400888962004
    - -0.508
    thetau_rad:
    - -0.3056936618510762
    - 0.827956912412407
    - 0.49197225575052567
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
  - - 5
    - P1
  - - 6
    - P1
  - - 7
    - P1
  - - 8
    - P1
  - - 9
    - P1
  - - 10
    - P1
  - - 11
    - P1
  - - 12
    - P1
  - - 13
    - P1
  - - 14
    - P1
  stall:
    window_steps: 20
    fraction: 0.2
  escape:
    gain_factor: 10.0
    steps: 20
    max_attempts: 3
control:
  law: planned
  lambda_per_s: 10.0
  converged_error_px: 0.5
  converged_hold_s: 1.0
  timeout_s: 60.0
robot:
  X_WBase:
    translation_m:
    - -0.55
    - 0.1
    - 0.3
    thetau_rad:
    - 0.0
    - 0.0
    - 0.0
  X_WT:
    translation_m:
    - 0.0
    - 0.0
    - 0.2
    thetau_rad:
    - 3.141592653589793
    - 0.0
    - 0.0
  q_seed_rad:
  - 1.6841
  - -0.8826
  - 0.9152
  - -0.9514
  - -1.0822
  - -2.0644
  damping: 0.05
  sigma_threshold: 0.05
  joint_limit_margin_rad: 0.1
vision:
  threshold_gray: 128.0
  min_area_px: 4.0
  max_area_px: 20000.0
  gate_px: 20.0
