# Panda with a 1.2 kg tool on a wrist force/torque sensor that is biased, drifts and is noisy
# (the servo's simulated sensor), under the controller's admittance (K* 500 N/m, 20 N·m/rad):
# uncompensated, the tool's weight (11.8 N) reads as a push and the tool sags about 24 mm. The
# controller identifies the payload from three static poses (~/capture_payload_pose), takes its
# weight off every reading and filters the rest (sensor.lowpass_hz); tests/payload_peer.py
# drives it from rclpy and judges the sag from joint_states with Pinocchio.
/**:
  ros__parameters:
    robot: panda
    task: pose
joint_servo:
  ros__parameters:
    initial_positions: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
    sensor:
      noise: 0.05
      bias: [1.5, -0.8, 2.0, 0.05, -0.03, 0.02]
      drift: [0.002, -0.001, 0.003, 0.0001, 0.0, -0.0001]
      payload:
        mass: 1.2
        com: [0.01, -0.02, 0.06]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    criterion:
      joint_limits: 5.0
    admittance:
      # Critically damped: D* = 2·√(K*·M*).
      mass: [2.0, 2.0, 2.0, 0.05, 0.05, 0.05]
      damping: [63.2456, 63.2456, 63.2456, 2.0, 2.0, 2.0]
      stiffness: [500.0, 500.0, 500.0, 20.0, 20.0, 20.0]
    sensor:
      tare_samples: 200
      lowpass_hz: 20.0
