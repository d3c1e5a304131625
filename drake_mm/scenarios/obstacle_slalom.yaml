# A slalom (ours, not in the paper): a straight line h_d(t) = [0.15 t, 0, 0.47] m with
# four low obstacles (below the arm) on alternating sides; the platform weaves between
# them through the null space while the end-effector keeps to the line.  Controller and
# compensator as in trajectory_tracking.yaml; the obstacle avoidance and the sensor are
# the project's defaults (drake_mm/schema/obstacles.py).
name: obstacle_slalom
description: "Slalom: a straight line with four low obstacles on alternating sides"
duration: 60.0                        # ours
initial_q: [-0.43, 0.0, 0.0, 0.0, 0.6065, -1.2346]   # ours: the end-effector on h_d(0)
reference:
  problem: trajectory_tracking
  curve: paper
  paper: {a: 0.15, b: 0.0, period_factor: 17.0, z: 0.47}   # b = 0: a straight line
obstacles:                            # ours
  - {shape: cylinder, position: [1.6, -0.45], radius: 0.15, height: 0.25}
  - {shape: cylinder, position: [3.2, 0.45], radius: 0.15, height: 0.25}
  - {shape: box, position: [4.8, -0.5], size: [0.3, 0.3], height: 0.25}
  - {shape: cylinder, position: [6.4, 0.45], radius: 0.15, height: 0.25}
controller:
  # Paper, section 5: the same in all four experiments.
  K: [0.12, 0.12, 0.12]
  L_K: [0.15, 0.15, 0.15]
  D: [0.14, 0.2, 0.02, 0.02, 0.02]
  L_D: [0.7, 1.0, 0.1, 0.1, 0.1]
  k_v: [1.0, 1.0, 1.0]
  limits: [1.0, 2.0, 1.5, 1.5, 1.5]   # 1 m/s, 2 rad/s, 1.5 rad/s per joint
  W: [1.0, 1.0, 1000.0, 1000.0, 500.0]   # ours: the arm kept near theta_d (docs/control_quality.md, secondary objective)
  period: 0.005                       # ours: 200 Hz sampled controller (was 100 Hz)
  v_c_dot: exact                      # ours: d/dt of eq. (8) along the ideal motion, not a backward difference
  theta_d: [0.0, 0.6065, -1.2346]     # paper: manipulability optimum
compensator:
  mode: adaptive                      # platform compensated, arm passed through (paper)
  H: [33.4, 16.7]                     # paper
  initial_error: 0.3                  # paper: 30 % error in the initial parameters
  error_signs: [1, 1, 1, -1, 1, -1]   # ours: which way each parameter is wrong
  K_v: [30.0, 30.0]                   # ours: tuned, drake_mm/scenarios/sweeps/compensator_tuning*.yaml
  L_v: [1.0, 1.0]                     # ours (was [1, 2]: omega_ref beyond 2 rad/s at the start)
  gamma: [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]   # ours: tuned, drake_mm/scenarios/sweeps/compensator_tuning*.yaml
  Gamma: [0.0001, 0.0001, 0.0001, 0.0001, 0.0001, 0.0001]   # ours (sigma-modification; 1e-3 biased u by 2e-4 m/s)
  bound: {mode: projection, relative: 2.0, parameters: [1, 2]}   # ours: theta_1, theta_2 kept in [-chi_hat(0), 3 chi_hat(0)] (docs/reliability.md, faults: sensor noise)
# obstacle_avoidance, sensor: the project's defaults.
