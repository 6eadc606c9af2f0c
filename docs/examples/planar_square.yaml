# Four marks on a square plate (docs/targets.md): the smallest planar target.
name: planar_square
target: {preset: planar_grid, rows: 2, columns: 2, spacing_m: 0.12}
poses:
  X_TD: {look_at: {eye_m: [0.0, 0.0, -0.5], target_m: [0.0, 0.0, 0.0]}}
  X_TC_initial: {look_at: {eye_m: [-0.25, 0.35, -0.4], target_m: [0.0, 0.0, 0.0], roll_deg: 60}}
d_star_estimate_m: 0.5
