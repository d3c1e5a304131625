# Paper, section 5, experiment 3: path following along a path like experiment 2's.
name: path_following
description: "Path following: P(s) = [0.15 s, sin(pi s / 17), 0.47], |v_hd| = v_P / (1 + k1 |h~|) (Figs. 19-24)"
duration: 60.0                        # ours
initial_q: [-0.5, -0.1, 0.0, 0.0, 0.6065, -1.2346]   # ours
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
  D: [0.14, 0.2, 0.02, 0.02, 0.02]
  L_D: [0.7, 1.0, 0.1, 0.1, 0.1]
  k_v: [1.0, 1.0, 1.0]
  limits: [1.0, 2.0, 1.5, 1.5, 1.5]   # 1 m/s, 2 rad/s, 1.5 rad/s per joint
  W: [1.0, 1.0, 1000.0, 1000.0, 500.0]   # ours: as in trajectory_tracking (docs/control_quality.md, secondary objective; docs/obstacles.md, the layout study)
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
  gamma: [2.0, 2.0, 1000.0, 0.1, 100.0, 0.1]   # ours: P(0)^-1 of the least-squares gain, drake_mm/scenarios/sweeps/compensator_tuning_3.yaml ... _5.yaml
  composite: {enabled: true, K_e: [100.0, 50.0], gain: least_squares}   # ours: the estimates settle, drake_mm/scenarios/sweeps/compensator_tuning_4.yaml, _5.yaml
  Gamma: [0.0001, 0.0001, 0.0001, 0.0001, 0.0001, 0.0001]   # ours (sigma-modification; 1e-3 biased u by 2e-4 m/s)
  bound: {mode: projection, relative: 2.0, parameters: [1, 2]}   # ours: theta_1, theta_2 kept in [-chi_hat(0), 3 chi_hat(0)] (docs/reliability.md, faults: sensor noise)
# obstacle_avoidance, sensor: the project's defaults (no obstacle here).
# chi_true: identified on the simulated robot (python -m drake_mm identify); the
# initial chi_hat is chi_true with the error above.
chi_true: [0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848]
log_period: 0.05                      # ours
