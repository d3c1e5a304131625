# Paper, section 5, experiment 3: path following along a path like experiment 2's.
# On the 7-DOF Cyton-Alpha-like arm (drake_mm/models/urdf/cyton7_mobile_manipulator.urdf):
# the paper's values where it gives them, one entry per arm joint where it gives one
# per joint (D, L_D, k_v, limits); theta_d the arm's manipulability optimum.
name: cyton7_path_following
description: "Path following: P(s) = [0.15 s, sin(pi s / 17), 0.47], |v_hd| = v_P / (1 + k1 |h~|) (Figs. 19-24) - 7-DOF arm"
duration: 60.0                        # ours
robot:                                # the 7-DOF Cyton-Alpha-like arm (a model of ours)
  model_url: package://drake_mm/urdf/cyton7_mobile_manipulator.urdf
  end_effector_frame: tool_center     # a <frame> on the gripper link: h is its origin
initial_q: [-0.5, -0.1, 0.0, 0.0, 0.7974, 0.0, -1.1911, 0.0, -0.4592, 0.0]   # ours
reference:
  problem: path_following
  curve: paper
  paper: {a: 0.15, b: 1.0, period_factor: 17.0, z: 0.47}   # the paper: "a similar path"
  s_range: [0.0, 68.0]                # ours: two periods of the sine
  v_P: 0.2                            # ours
  k1: 5.0                             # ours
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
  theta_d: [0.0, 0.7974, 0.0, -1.1911, 0.0, -0.4592, 0.0]   # the arm's manipulability optimum (drake_mm.robot.kinematics)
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
