# Planar 3R of the seeds (robots/planar3r.urdf), simulated plant. Start configuration
# q = [20°, 30°, 20°] (the seed's obstacle example): w = 0.81 for the (x, y) task (far from
# the fold q2 = ±180°), every joint far inside its ±2π limits.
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
    regularisation:
      delta0: 0.001
      w0: 0.05
trajectory_generator:
  ros__parameters:
    max_linear_speed: 0.5
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.05
