# Seed 000 §5.2, first example, through the four processes: the tip goes down the vertical line
# x = 1.6851 from q = [20°, 30°, 20°] to y = 0 in 1 s while the null space tracks
# q2* = [45°, -70°, 0°] with H = 10·I (the seed's 0.2·I is too weak in SI units at 1 kHz; see
# the README), so no link enters the obstacle [0.5, 1] x [-1, 0].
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
      joint_gain: 10.0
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
