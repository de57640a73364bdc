# Panda: a straight line of the flange, 15 cm along +y and 10 cm up from the ready pose, holding
# the orientation, in 0.667 s, with the joint-limit distance (seed 001 eq. 2.61-2.62) in the null space.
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
trajectory_generator:
  ros__parameters:
    # 0.667 s for the line: a quintic's peak speed is 1.875·d/T (0.31 and 0.51 m/s), its peak
    # acceleration 5.77·d/T² (1.5 and 2.3 m/s²).
    max_linear_speed: 1.0
    max_linear_acceleration: 4.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.306891, 0.15, 0.690282]
      rpy: [-3.141593, 0.0, -0.785398]
      duration: 0.667
