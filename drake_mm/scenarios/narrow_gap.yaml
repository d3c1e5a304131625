# A gap narrower than the platform (ours, not one of the paper's runs): straight-line
# tracking towards a wall 6 m wide across the line, its gap 0.45 m, the platform 0.497 m
# wide.  No contact-free way on along the line exists: the look-ahead finds no arc
# through the gap and steers along the wall, the task is held back, and after
# safety.stall_time the run ends blocked (exit status 5).  tests/test_safety_layer.py.
name: narrow_gap
description: "A wall with a gap narrower than the platform: the safety layer stops the robot (blocked)"
duration: 40.0                        # ours
initial_q: [-0.43, 0.0, 0.0, 0.0, 0.6065, -1.2346]   # ours: the end effector on the line
reference:
  problem: trajectory_tracking
  curve: paper
  paper: {a: 0.15, b: 0.0, period_factor: 17.0, z: 0.47}   # ours: a straight line along x
obstacles:                            # ours: the paper does not give the obstacle's place
  # ours: a wall across the way, 6 m wide, with a gap of 0.45 m on the line
  - {shape: box, position: [2.0, 1.6125], size: [0.4, 2.775], height: 0.25}
  - {shape: box, position: [2.0, -1.6125], size: [0.4, 2.775], height: 0.25}
controller:
  # Paper, section 5: the same in all four experiments.
  K: [0.12, 0.12, 0.12]
  L_K: [0.15, 0.15, 0.15]
  D: [0.14, 0.2, 0.02, 0.02, 0.02]
  L_D: [0.7, 1.0, 0.1, 0.1, 0.1]
  k_v: [1.0, 1.0, 1.0]
  limits: [1.0, 2.0, 1.5, 1.5, 1.5]   # 1 m/s, 2 rad/s, 1.5 rad/s per joint
  W: [1.0, 1.0, 1.0, 1.0, 1.0]        # ours: the paper does not give W
  period: 0.005                       # ours: 200 Hz sampled controller (was 100 Hz)
  v_c_dot: exact                      # ours: d/dt of eq. (8) along the ideal motion, not a backward difference
  theta_d: [0.0, 0.6065, -1.2346]     # paper
compensator:
  mode: adaptive                      # platform compensated, arm passed through (paper)
  H: [33.4, 16.7]                     # paper
  initial_error: 0.3                  # paper: 30 % error in the initial parameters
  error_signs: [1, 1, 1, -1, 1, -1]   # ours: which way each parameter is wrong
  K_v: [30.0, 30.0]                   # ours: tuned, drake_mm/scenarios/sweeps/compensator_tuning*.yaml
  L_v: [1.0, 1.0]                     # ours (was [1, 2]: omega_ref beyond 2 rad/s at the start)
  gamma: [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]   # ours: tuned, drake_mm/scenarios/sweeps/compensator_tuning*.yaml
  Gamma: [0.0001, 0.0001, 0.0001, 0.0001, 0.0001, 0.0001]   # ours (sigma-modification; 1e-3 biased u by 2e-4 m/s)
  bound: {mode: projection, relative: 2.0, parameters: [1, 2]}   # ours: theta_1, theta_2 kept in [-chi_hat(0), 3 chi_hat(0)] (docs/reliability.md, sensor noise)
obstacle_avoidance:
  k_uobs: 0.5                         # paper
  k_wobs: 0.9                         # paper
  r: 1.0                              # ours: interaction zone radius (m)
  I: 0.05                             # ours: impedance Z = I p^2 + B p + K
  B: 0.5
  K: 0.25
sensor:
  max_range: 2.0                      # ours
  period: 0.02                        # ours: 50 Hz scan
# chi_true: identified on the simulated robot (python -m drake_mm identify); the
# initial chi_hat is chi_true with the error above.
chi_true: [0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848]
log_period: 0.05                      # ours
