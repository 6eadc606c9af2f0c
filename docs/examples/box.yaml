# Three faces of a 20 x 16 x 12 cm box, a 2 x 2 grid of marks on each (docs/targets.md).
name: box
target: {preset: box, size_m: [0.2, 0.16, 0.12], spacing_m: 0.06}
poses:
  X_TD: {look_at: {eye_m: [-0.3, -0.3, -0.3], target_m: [0.0, 0.0, 0.06]}}
  X_TC_initial: {look_at: {eye_m: [-0.36, -0.24, -0.34], target_m: [0.0, 0.0, 0.06], roll_deg: 30}}
d_star_estimate_m: 0.3
