# The README's fault table: each fault and each paper scenario under the three
# compensator modes (adaptive, fixed: chi_hat held at its initial, wrong value, none:
# v_ref = v_c).  Every fault value is ours (the paper injects none).
#   drake-mm fault-table --out out/fault_table      (this sweep + the README table)
#   drake-mm sweep drake_mm/scenarios/sweeps/fault_table.yaml --out out/fault_table
description: "Faults x compensator modes (the README's fault table)"
base: trajectory_tracking            # the packaged experiment; cases on it unless named
cases:
  - {name: point_stabilization, base: point_stabilization}
  - {name: trajectory_tracking}
  - {name: path_following, base: path_following}
  - {name: obstacle_avoidance, base: obstacle_avoidance}
  - name: payload +10 kg at 20-40 s   # load transportation: put on at 20 s, off at 40 s,
    set:                              # carried 0.15 m ahead of the reference point, 0.30 m up
      - {field: faults.payload.mass, value: 10.0}
      - {field: faults.payload.on_time, value: 20.0}
      - {field: faults.payload.off_time, value: 40.0}
      - {field: faults.payload.position, value: [0.15, 0.0, 0.30]}
  - name: 50 % parameter error
    set: [{field: compensator.initial_error, value: 0.5}]
  - name: 70 % parameter error
    set: [{field: compensator.initial_error, value: 0.7}]
  - name: sensor noise                # 2 mm, 2 mrad on odometry and encoders;
    set:                              # 1 cm/s, 0.02 rad/s on the velocities; seeded
      - {field: faults.noise.q_sigma, value: [0.002, 0.002, 0.002, 0.002, 0.002, 0.002]}
      - {field: faults.noise.v_sigma, value: [0.01, 0.02, 0.01, 0.01, 0.01]}
      - {field: faults.noise.seed, value: 1}
  - name: low lateral grip            # 2 % of m/h: about 45 x the nominal slip
    set: [{field: robot.lateral_grip, value: 0.02}]
  - name: obstacle appears late       # appears 4 s in, 0.6 m away (normally seen at 1 m)
    base: obstacle_avoidance
    set: [{field: "obstacles[0].appear_time", value: 4.0}]
grid:
  - {field: compensator.mode, values: [adaptive, fixed, none]}
# The table's columns: RMS |h_d - h| over the second half, RMS |v_c - v| of the
# platform over the run and its second half, peak |v_ref| / limit.
metrics: [true_rms_error_second_half_m, rms_v_tilde, rms_v_tilde_second_half,
          v_ref_peak_ratio]
group_by: compensator.mode
