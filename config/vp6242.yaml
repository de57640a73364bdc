# DENSO VP6242 (robots/vp6242.urdf), full pose task, simulated plant. Start configuration
# q = [0, 0.3, 1.6, 0, 0.9, 0] rad: elbow bent, wrist bent 0.9 rad away from the wrist
# singularity (q5 = 0), every joint at least 0.3 rad from its limits.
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
    max_linear_speed: 0.2
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
