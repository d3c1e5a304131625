# Tuning the compensator's own gains (ours; the paper gives only H): K_v x gamma x
# Gamma on trajectory tracking, with the paper's kinematic gains, 30 % initial error.
# Short runs (30 s) from a pose whose end effector starts 19 mm from h_d(0) (the
# paper's start shifted by [+0.07, +0.1] m), so the second half measures the
# steady error the compensator leaves rather than the kinematic transient (whose
# time constant 1/K = 8.3 s is the paper's).
#   drake-mm sweep drake_mm/scenarios/sweeps/compensator_tuning.yaml --out out/compensator_tuning --workers 1
description: "Compensator gains K_v x gamma x Gamma (trajectory tracking, 30 s)"
base: trajectory_tracking
set:
  - {field: duration, value: 30.0}
  - {field: initial_q, value: [-0.4303, 0.0, 0.0, 0.0, 0.6065, -1.2346]}
grid:
  - {field: compensator.K_v, values: [[10.0, 10.0], [30.0, 30.0], [60.0, 60.0]]}
  - {field: compensator.gamma, values: [[2, 2, 2, 2, 2, 2], [0.5, 0.5, 0.5, 0.5, 0.5, 0.5], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]]}
  - {field: compensator.Gamma, values: [[0.001, 0.001, 0.001, 0.001, 0.001, 0.001], [0.00001, 0.00001, 0.00001, 0.00001, 0.00001, 0.00001]]}
metrics: [true_rms_error_second_half_m, rms_v_tilde_second_half, v_ref_peak_ratio]
group_by: compensator.K_v
