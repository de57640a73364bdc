# Seed 000 §5.2, first example, with the seed's own law through the four processes: open loop
# (pose_gain 0: q̇* = J⁺·V* + (I − J⁺J)·H·(q2* − q)), its cubic y0·(1 − 3t² + 2t³)
# (cartesian_profile: cubic), H = 0.2·I read as applied to the error in degrees with q̇ in rad/s
# (0.2·180/π = 11.459/s).
# Compared with seed_obstacle_nullspace (pose_gain 20, quintic, H = 10·I) in docs/design.md.
/**:
  ros__parameters:
    robot: planar3r
    task: planar_position
joint_servo:
  ros__parameters:
    initial_positions: [0.3490658504, 0.5235987756, 0.3490658504]
kinematic_controller:
  ros__parameters:
    pose_gain: 0.0
    null_space:
      joint_target: [0.7853981634, -1.2217304764, 0.0]
      joint_gain: 11.4591559026
trajectory_generator:
  ros__parameters:
    cartesian_profile: cubic
    # Open loop nothing pulls the tip back to its line: it ends 0.9 mm (radians) and 3.8 mm
    # (degrees, the joints at their speed limit) from the goal in the library run, and 1.6 mm
    # and 4.6-5.0 mm through the suite (the saturated phase depends on the timing); past 1 mm
    # the generator would abort what is the seed's result.
    position_tolerance: 0.01
    # The seed's 1 s motion (1.39 m; the cubic peaks at 2.09 m/s and 8.34 m/s²).
    max_linear_speed: 3.0
    max_linear_acceleration: 10.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [1.685086, 0.0, 0.0]
      duration: 1.0
