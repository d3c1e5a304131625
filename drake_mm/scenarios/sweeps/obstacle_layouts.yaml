# Obstacle avoidance with the safety layer on, where avoidance matters: random layouts of
# 2-5 low obstacles whose nearest edge stands 0.1-0.5 m beside the end effector's ground
# track (the platform, 0.497 m wide, must leave the track for most of them), on both
# sides, at least 1.5 m apart along it (5 of them fit beside the 60 s straight line,
# 9 m long, in 5-75 % of it), beside three references (the paper's trajectory,
# a straight line, the paper's path), every run with the obstacle run's file (W = I: the
# null-space avoidance of eqs. 10-12 can turn the platform) and the project's defaults.
#   drake-mm sweep drake_mm/scenarios/sweeps/obstacle_layouts.yaml --out out/obstacle_layouts
#   python -m drake_mm.studies.avoidance_study out/obstacle_layouts   # rates, figures
# Success: complete, no contact, RMS |h~| <= 10 mm over the last 15 % of the run.
# The narrow gap the platform cannot pass (expected: blocked) is
# drake_mm/scenarios/narrow_gap.yaml.  Every value here is ours.
description: "Safety layer on random close layouts: 2-5 obstacles x 3 references"
base: obstacle_avoidance
set:
  - {field: duration, value: 60.0}   # the obstacle run's own duration
  # eq. (30) alone, as when this study's numbers in the docs were measured (the paper
  # files adapt with the least-squares composite law, compensator_tuning_5.yaml)
  - {field: compensator.gamma, value: [0.5, 0.5, 0.1, 0.1, 0.1, 0.1]}
  - {field: compensator.composite.enabled, value: false}
cases:
  - {name: paper_trajectory}
  - name: straight_line       # h_d(t) = [0.15 t, 0, 0.47], the end-effector starting on it
    set:
      - {field: reference.paper.b, value: 0.0}
      - {field: "initial_q[0]", value: -0.43}
      - {field: "initial_q[1]", value: 0.0}
  - name: paper_path
    base: path_following
    set:
      - {field: controller.W, value: [1.0, 1.0, 1.0, 1.0, 1.0]}
      - {field: obstacle_avoidance.K, value: 0.25}
      - {field: sensor.max_range, value: 2.0}
samples: 70                 # layouts per reference: 210 runs
seed: 23
obstacle_layout:
  count: [2, 5]
  along: [0.05, 0.75]       # the last obstacle leaves >= 25 % of the track (15 s) to recover
  edge_offset: [0.1, 0.5]   # nearest edge from the end-effector's ground track
  spacing: 1.5              # m along the track between two obstacles
  radius: [0.08, 0.2]
  box_size: [0.15, 0.4]
  margin: 0.08              # from the whole track (a curve may bend closer) and the start
metrics: [rms_error_last_15pct_m, min_clearance_m, v_ref_firmware_peak_ratio]
group_by: case
