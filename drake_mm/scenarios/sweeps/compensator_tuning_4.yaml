# Fourth tuning step (ours): composite adaptation (compensator.composite) on top of
# compensator_tuning_3's choice, gamma = [2, 2, 10, 0.1, 10, 0.1].  Eq. (30) alone
# learns from the velocity error: it moves chi_hat wherever that error is smallest
# (theta_hat_1, theta_hat_2 ended 2-4 x the identified values, theta_hat_4,
# theta_hat_6 followed the trajectory's period by +-3 %).  The prediction-error term
# pulls chi_hat to what eq. (3) fits to the robot's own v_ref and v.  Path following
# is the run where theta_hat_6 moved most.
#   drake-mm sweep drake_mm/scenarios/sweeps/compensator_tuning_4.yaml --out out/compensator_tuning_4 --workers 2
description: "gamma of theta_4, theta_6 x composite K_e (path following, 60 s)"
base: path_following
set:
  - {field: compensator.composite.gain, value: constant}   # gamma^-1, as eq. (30)
  - {field: compensator.composite.enabled, value: true}
grid:
  - {field: compensator.gamma, values: [[2.0, 2.0, 10.0, 0.1, 10.0, 0.1], [2.0, 2.0, 10.0, 0.3, 10.0, 0.3], [2.0, 2.0, 10.0, 1.0, 10.0, 1.0]]}
  - {field: compensator.composite.K_e, values: [[33.4, 16.7], [100.0, 50.0]]}
metrics: [true_rms_error_second_half_m, rms_error_second_half_m, chi_hat_worst_range_last_10pct, chi_hat_sign_changes, v_ref_peak_ratio]
group_by: compensator.gamma
