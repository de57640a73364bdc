# VP6242: a 10 cm straight line of the flange along -y (and 5 cm down) from the vp6242.yaml start,
# holding the orientation, in 0.667 s.
/**:
  ros__parameters:
    robot: vp6242
    task: pose
joint_servo:
  ros__parameters:
    initial_positions: [0.0, 0.3, 1.6, 0.0, 0.9, 0.0]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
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
      position: [0.308478, -0.1, 0.367747]
      rpy: [3.141593, 0.341593, 3.141593]
      duration: 0.667
