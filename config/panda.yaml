# Franka Panda (robots/panda.urdf), full pose task with one redundant joint, simulated plant.
# Start configuration: the usual "ready" pose q = [0, -0.785, 0, -2.356, 0, 1.571, 0.785].
# The null space keeps the joints near the middle of their ranges (seed 001 eq. 2.61-2.62).
/**:
  ros__parameters:
    robot: panda
    task: pose
joint_servo:
  ros__parameters:
    initial_positions: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    criterion:
      joint_limits: 5.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
trajectory_generator:
  ros__parameters:
    max_linear_speed: 0.2
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
