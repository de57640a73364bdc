# Seed 000 §5.2, second example, with the seed's own law through the four processes: open loop
# (pose_gain 0: q̇* = J⁺·V* + (I − J⁺J)·K_P·∂w/∂q), its cubic (cartesian_profile: cubic), K_P = 20.
# From q = [180°, -170°, -10°] the tip goes straight down to y = -0.1 in 1 s. Compared with
# seed_singularity_manipulability (pose_gain 20, quintic) in docs/design.md.
/**:
  ros__parameters:
    robot: planar3r
    task: planar_position
joint_servo:
  ros__parameters:
    initial_positions: [3.1415926536, -2.9670597284, -0.1745329252]
kinematic_controller:
  ros__parameters:
    pose_gain: 0.0
    criterion:
      manipulability: 20.0
trajectory_generator:
  ros__parameters:
    cartesian_profile: cubic
    max_linear_speed: 3.0
    max_linear_acceleration: 10.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.284808, -0.1, 0.0]
      duration: 1.0
