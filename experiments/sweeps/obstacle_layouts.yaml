# Obstacle avoidance beyond the tuned scenario: random layouts of 1-4 low obstacles
# beside three references (the paper's trajectory, a straight line, the paper's path),
# every run with the project's avoidance defaults (sensor, zone, impedance).
#   drake-mm sweep experiments/sweeps/obstacle_layouts.yaml --out out/obstacle_layouts
#   python -m drake_mm.studies.avoidance_study out/obstacle_layouts   # rate, figures
# Success (issue's rule): complete, no contact, RMS |h~| <= 10 mm over the last 15 %.
# Every value here is ours.
description: "Avoidance defaults on random layouts: 1-4 obstacles x 3 references"
base: trajectory_tracking
set:
  - {field: duration, value: 40.0}
cases:
  - {name: paper_trajectory}
  - name: straight_line       # h_d(t) = [0.15 t, 0, 0.47], the end-effector starting on it
    set:
      - {field: reference.paper.b, value: 0.0}
      - {field: "initial_q[0]", value: -0.43}
      - {field: "initial_q[1]", value: 0.0}
  - name: paper_path
    base: path_following
samples: 40                 # layouts per reference: 120 runs
seed: 10
obstacle_layout:
  count: [1, 4]
  along: [0.1, 0.7]         # the last obstacle leaves >= 30 % of the track to recover
  lateral_offset: [0.45, 0.9]
  radius: [0.08, 0.2]
  box_size: [0.15, 0.4]
  margin: 0.15              # from the end-effector's ground track (and the start pose)
metrics: [rms_error_last_15pct_m, min_clearance_m, v_ref_firmware_peak_ratio]
group_by: case
