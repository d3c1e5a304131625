# A target the arm can reach only by folding its elbow past its limit (ours, not one of
# the paper's runs): point stabilisation to a point just ahead of and below the shoulder,
# with the platform made costly to move (W), as for fine work with the arm.  Today's
# eq. (12) lets theta_3 run into its limit; controller.joint_limit_margin > 0 adds the
# joint-limit term of ours to v0 and keeps it out of the band (experiments/joint_limits.py
# runs both and draws docs/joint_limits.png).
name: joint_limits
description: "Elbow folded towards its limit: eq. (12) with and without the joint-limit term"
duration: 60.0                        # ours
initial_q: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]   # ours: the arm at theta_d
reference:
  problem: point_stabilization
  target: [0.11, 0.0, 0.42]           # ours: 7 cm below the shoulder, 1 cm ahead of it
controller:
  K: [0.12, 0.12, 0.12]               # paper
  L_K: [0.15, 0.15, 0.15]             # paper
  D: [0.14, 0.2, 0.02, 0.02, 0.02]    # paper
  L_D: [0.7, 1.0, 1.0, 1.0, 1.0]      # ours: the arm's null-space rates up to 1 rad/s
  k_v: [1.0, 1.0, 1.0]                # paper
  limits: [1.0, 2.0, 1.5, 1.5, 1.5]   # paper
  W: [300.0, 300.0, 1.0, 1.0, 1.0]    # ours: the platform made costly to move
  period: 0.01                        # ours
  theta_d: [0.0, 0.6065, -1.2346]     # paper
  joint_limit_margin: 0.0             # ours: off here (today's eq. 12); the script sets 0.4 rad
  joint_limit_gain: 200.0             # ours
compensator:
  mode: adaptive                      # paper
  initial_error: 0.3                  # paper
chi_true: [0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848]   # as the paper's runs
log_period: 0.05                      # ours
