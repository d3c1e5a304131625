# The platform driven into a wall it cannot pass (ours, not one of the paper's runs):
# point stabilisation to a target beyond a wall that the range sensor does not see
# (appear_time after the run), so the platform pushes against it from t = 5.7 s on.
# Shows what the adaptive compensator's chi_hat and v_ref do while the platform is
# blocked (experiments/blocked_platform.py, docs/blocked_platform.png).
name: blocked_platform
description: "Platform blocked by a wall: chi_hat and v_ref under eq. (30)"
duration: 25.0                        # ours
initial_q: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]   # ours
reference:
  problem: point_stabilization
  target: [2.5, 0.0, 0.49]            # ours: 2 m beyond the wall
obstacles:                            # ours: a wall across the way, hidden from the sensor
  - {shape: box, position: [1.0, 0.0], size: [0.1, 2.0], height: 0.25, appear_time: 1000.0}
guards:
  on_collision: continue              # ours: record the contact and go on pushing
