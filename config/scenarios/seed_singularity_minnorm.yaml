# Seed 000 §5.2, second example, through the four processes: from q = [180°, -170°, -10°]
# (tip at (0.2849, 0.1736), from the angles; the seed prints (0.28, 0.27)) the tip goes straight
# down to y = -0.1 in 1 s with Kp = 0 (minimum norm): the arm folds through
# q2 = ±180°.
/**:
  ros__parameters:
    robot: planar3r
    task: planar_position
joint_servo:
  ros__parameters:
    initial_positions: [3.1415926536, -2.9670597284, -0.1745329252]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    criterion:
      manipulability: 0.0
trajectory_generator:
  ros__parameters:
    # The seed's 1 s motion (up to 1.39 m) needs more than the planar3r.yaml limits.
    max_linear_speed: 3.0
    max_linear_acceleration: 10.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.284808, -0.1, 0.0]
      duration: 1.0
