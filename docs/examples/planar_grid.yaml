# A planar 3 x 3 grid of marks (docs/targets.md): every other section has its defaults.
name: planar_grid
target: {preset: planar_grid, rows: 3, columns: 3, spacing_m: 0.06}
poses:
  X_TD: {look_at: {eye_m: [0.0, 0.0, -0.5], target_m: [0.0, 0.0, 0.0]}}
  X_TC_initial: {look_at: {eye_m: [0.15, -0.1, -0.6], target_m: [0.0, 0.0, 0.0], roll_deg: 40}}
d_star_estimate_m: 0.5
