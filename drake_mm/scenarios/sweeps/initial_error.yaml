# Robustness to the initial parameter error: chi_hat(0) = (1 + e * signs) * chi for
# e = 0 ... 90 %, under the three compensator modes, from 5 initial poses of the
# platform drawn at random around the paper's start (trajectory tracking, 60 s).
# The pose spread and the seed are ours.
#   drake-mm sweep drake_mm/scenarios/sweeps/initial_error.yaml --out out/initial_error
description: "Initial parameter error 0-90 % x compensator mode x 5 initial poses"
base: trajectory_tracking
set:
  # eq. (30) alone, as when this study's numbers in the docs were measured (the paper
  # files adapt with the least-squares composite law, compensator_tuning_5.yaml)
  - {field: compensator.gamma, value: [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]}
  - {field: compensator.composite.enabled, value: false}
grid:
  - field: compensator.initial_error
    values: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
  - field: compensator.mode
    values: [adaptive, fixed, none]
samples: 5                            # initial poses (the same five at every grid point)
seed: 2012
random:                               # ours: 5 cm, 5 cm, 0.1 rad around [-0.5, -0.1, 0]
  - {field: "initial_q[0]", distribution: normal, mean: 0.0, std: 0.05, add_to_base: true}
  - {field: "initial_q[1]", distribution: normal, mean: 0.0, std: 0.05, add_to_base: true}
  - {field: "initial_q[2]", distribution: normal, mean: 0.0, std: 0.1, add_to_base: true}
metrics: [true_rms_error_second_half_m, rms_v_tilde_second_half, v_ref_peak_ratio]
group_by: compensator.mode
