# Second tuning step (ours): the first (compensator_tuning.yaml) picked a fast
# adaptation (gamma = 0.1), which made v_ref exceed the limits in the first 0.03 s
# (theta_1, theta_2 multiply sigma, large only in transients, and were adapted at
# 50 /s).  Here theta_1, theta_2 adapt slower than theta_3..theta_6, with K_v and the
# controller's period.  Same short runs as compensator_tuning.yaml.
#   drake-mm sweep drake_mm/scenarios/sweeps/compensator_tuning_2.yaml --out out/compensator_tuning_2 --workers 1
description: "gamma of theta_1,2 x K_v x controller period (trajectory tracking, 30 s)"
base: trajectory_tracking
set:
  - {field: duration, value: 30.0}
  - {field: initial_q, value: [-0.4303, 0.0, 0.0, 0.0, 0.6065, -1.2346]}
grid:
  - {field: compensator.gamma, values: [[2, 2, 0.1, 0.1, 0.1, 0.1], [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]]}
  - {field: compensator.K_v, values: [[30.0, 30.0], [60.0, 60.0]]}
  - {field: controller.period, values: [0.01, 0.005]}
metrics: [true_rms_error_second_half_m, rms_v_tilde_second_half, v_ref_peak_ratio]
group_by: compensator.gamma
