# Panda: a straight line of the flange, 15 cm along +y and 10 cm up from the ready pose, holding
# the orientation, in 2 s, with the joint-limit distance (seed 001 eq. 2.61-2.62) in the null space.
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
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.306891, 0.15, 0.690282]
      rpy: [-3.141593, 0.0, -0.785398]
      duration: 2.0
