"""The simulated mobile manipulator: model, kinematics, low-level loops and sensors."""
