# Fifth tuning step (ours): composite adaptation with the least-squares gain
# (compensator.composite.gain: least_squares, K_e = [100, 50]) on the four paper runs.
# With the constant gain of compensator_tuning_4 (gamma^-1), theta_hat_6 kept answering
# what the model (3) leaves unexplained and moved by 1.3-4.3 % over the last 10 % of
# path following; the least-squares gain decays with the information in the data, so
# the estimates settle.  The grid: how slowly theta_3 and theta_5 (m b times small
# constants, their regressor entries below the model's residual) adapt.  The largest
# range of one estimate over the last 10 % (point / tracking / path / obstacle):
# gamma_3 = gamma_5 = 10: 0.16 / 1.04 / 1.44 / 0.45 %; both 100: 0.03 / 0.55 / 0.40 /
# 1.44 % (theta_hat_3 drifting steadily); gamma_3 = 1000, gamma_5 = 100: 0.03 / 0.20 /
# 0.36 / 0.24 %, the paper files' choice; tracking unchanged within 0.02 mm.
#   drake-mm sweep drake_mm/scenarios/sweeps/compensator_tuning_5.yaml --out out/compensator_tuning_5 --workers 2
description: "gamma of theta_3, theta_5 with the least-squares composite gain (the four paper runs)"
cases:
  - {name: point, base: point_stabilization}
  - {name: tracking, base: trajectory_tracking}
  - {name: path, base: path_following}
  - {name: obstacle, base: obstacle_avoidance}
set:
  - {field: compensator.composite.enabled, value: true}
  - {field: compensator.composite.gain, value: least_squares}
  - {field: compensator.composite.K_e, value: [100.0, 50.0]}
grid:
  - {field: compensator.gamma, values: [[2.0, 2.0, 10.0, 0.1, 10.0, 0.1], [2.0, 2.0, 100.0, 0.1, 100.0, 0.1], [2.0, 2.0, 1000.0, 0.1, 100.0, 0.1]]}
metrics: [rms_error_second_half_m, final_error_m, chi_hat_worst_range_last_10pct, chi_hat_sign_changes, v_ref_peak_ratio]
group_by: compensator.gamma
