# The paper's target and poses with every other section's defaults (docs/targets.md);
# X_TD is paper.yaml's pure translation written as a look-at along T's +z.
name: paper_target
target: {preset: paper}
poses:
  X_TD: {look_at: {eye_m: [0.03, 0.01, -0.5000002], target_m: [0.03, 0.01, 0.0]}}
  X_TC_initial:
    translation_m: [-0.2730418768751357, 0.5337804902178096, -0.41248482300212663]
    thetau_rad: [0.8340223175004495, 0.03344850780365558, 1.0695480542850075]
d_star_estimate_m: 0.5
