# Third tuning step (ours): the adaptation gains of theta_3 and theta_5.  Both are
# m b times small constants (0.0011 and 0.013 on this robot) and their regressor
# entries (-omega omega_c, omega u_c) are small, so at gamma = 0.1 the velocity error
# the model (3) leaves unexplained moves them by tens of per cent over the last 10 %
# of a run (theta_hat_5 by 78 % in tracking, 120 % in path following) while they do
# nothing measurable for the tracking error.  Full-length paper runs; the same grid is
# run on path following (compensator_tuning_3_path.yaml).
#   drake-mm sweep drake_mm/scenarios/sweeps/compensator_tuning_3.yaml --out out/compensator_tuning_3 --workers 2
description: "gamma of theta_3, theta_5 (trajectory tracking, 60 s)"
base: trajectory_tracking
set:
  - {field: compensator.composite.enabled, value: false}   # eq. (30) alone
grid:
  - {field: compensator.gamma, values: [[0.5, 0.5, 0.1, 0.1, 0.1, 0.1], [0.5, 0.5, 1.0, 0.1, 1.0, 0.1], [0.5, 0.5, 10.0, 0.1, 10.0, 0.1], [0.5, 0.5, 100.0, 0.1, 100.0, 0.1], [2.0, 2.0, 10.0, 0.1, 10.0, 0.1]]}
metrics: [true_rms_error_second_half_m, rms_error_second_half_m, chi_hat_worst_range_last_10pct, chi_hat_sign_changes, v_ref_peak_ratio]
group_by: compensator.gamma
