# Trajectory tracking (the paper's section 5, experiment 2) with the whole end-effector
# orientation held fixed (tool pointing down, its turn about the vertical fixed too):
# the task h = [h_pos, h_or] of eq. (8) with m = 6 (the orientation rows are ours).
# On the 7-DOF Cyton-Alpha-like arm (drake_mm/models/urdf/cyton7_mobile_manipulator.urdf):
# the paper's values where it gives them, one entry per arm joint where it gives one
# per joint (D, L_D, k_v, limits).
name: cyton7_orientation_full
description: "Trajectory tracking with the end-effector orientation held fixed - 7-DOF arm"
duration: 60.0                        # ours
robot:                                # the 7-DOF Cyton-Alpha-like arm (a model of ours)
  model_url: package://drake_mm/urdf/cyton7_mobile_manipulator.urdf
  end_effector_frame: tool_center     # a <frame> on the gripper link: h is its origin
initial_q: [-0.5, -0.1, 0.0, 0.0, 0.7974, 0.0, -1.1911, 0.0, -1.1771, 0.0]   # ours: the arm at theta_d
reference:
  problem: trajectory_tracking
  curve: paper
  paper: {a: 0.15, b: 1.0, period_factor: 17.0, z: 0.47}   # paper
controller:
  # Paper, section 5: the same in all four experiments.
  K: [0.12, 0.12, 0.12]
  L_K: [0.15, 0.15, 0.15]
  D: [0.14, 0.2, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02]
  L_D: [0.7, 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
  k_v: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  limits: [1.0, 2.0, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5]   # 1 m/s, 2 rad/s, 1.5 rad/s per joint
  W: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # ours: the paper does not give W
  period: 0.005                       # ours: 200 Hz sampled controller (as the 3-DOF files)
  theta_d: [0.0, 0.7974, 0.0, -1.1911, 0.0, -1.1771, 0.0]   # ours: the optimum, wrist turned to point the tool down
  orientation_rpy: [0.0, 1.5707963267948966, 0.0]   # ours: R_d, the tool's x axis down
  K_or: [0.5, 0.5, 0.5]               # ours
  L_K_or: [0.3, 0.3, 0.3]             # ours
compensator:
  mode: adaptive                      # platform compensated, arm passed through (paper)
  H: [33.4, 16.7]                     # paper
  initial_error: 0.3                  # paper: 30 % error in the initial parameters
  error_signs: [1, 1, 1, -1, 1, -1]   # ours: which way each parameter is wrong
  K_v: [30.0, 30.0]                   # ours: as the 3-DOF files (tuned there)
  L_v: [1.0, 1.0]                     # ours: as the 3-DOF files
  gamma: [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]   # ours: eq. (30) alone, compensator_tuning_2.yaml (the 3-DOF paper files add composite adaptation: compensator_tuning_5.yaml)
  Gamma: [0.0001, 0.0001, 0.0001, 0.0001, 0.0001, 0.0001]   # ours (sigma-modification), as the 3-DOF files
  bound: {mode: projection, relative: 2.0, parameters: [1, 2]}   # ours: as the 3-DOF files (docs/reliability.md, faults: sensor noise)
obstacle_avoidance:
  k_uobs: 0.5                         # paper
  k_wobs: 0.9                         # paper
  r: 0.8                              # ours: interaction zone radius (m)
  I: 0.05                             # ours: impedance Z = I p^2 + B p + K
  B: 0.5
  K: 1.0
sensor:
  max_range: 2.0                      # ours
  period: 0.02                        # ours: 50 Hz scan
# chi_true: identified on this simulated robot (drake-mm identify --scenario
# THIS_FILE); the initial chi_hat is chi_true with the error above.
chi_true: [0.25021, 0.20047, 0.00111, 1.00062, 0.01297, 0.9984]
log_period: 0.05                      # ours
