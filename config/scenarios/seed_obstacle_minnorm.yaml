# Seed 000 §5.2, first example, through the four processes: the tip goes down the vertical line
# x = 1.6851 from q = [20°, 30°, 20°] to y = 0 in 1 s while the null space tracks
# q2* = [45°, -70°, 0°] with H = 0: the minimum-norm solution, which runs a link through the obstacle (compare
# seed_obstacle_nullspace).
/**:
  ros__parameters:
    robot: planar3r
    task: planar_position
joint_servo:
  ros__parameters:
    initial_positions: [0.3490658504, 0.5235987756, 0.3490658504]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    null_space:
      joint_target: [0.7853981634, -1.2217304764, 0.0]
      joint_gain: 0.0
trajectory_generator:
  ros__parameters:
    # The seed's 1 s motion (up to 1.39 m) needs more than the planar3r.yaml limits.
    max_linear_speed: 3.0
    max_linear_acceleration: 10.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [1.685086, 0.0, 0.0]
      duration: 1.0
