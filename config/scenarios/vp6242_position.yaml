# VP6242 with a position-only task (task position, 3 rows): the tool's orientation is free, so
# three joints of freedom are left, used in the null space by the manipulability gradient of the
# position rows (seed 000 §5.2, K = Kp·∂w/∂q; 0 gives minimum norm). The goal: 10 cm along -y
# and 5 cm down from the vp6242.yaml start; its orientation is ignored.
/**:
  ros__parameters:
    robot: vp6242
    task: position
joint_servo:
  ros__parameters:
    initial_positions: [0.0, 0.3, 1.6, 0.0, 0.9, 2.0]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
    criterion:
      # Measured through tests/tool_axis_peer.py: w at six goals ×1.039 of minimum norm's with
      # 200, ×1.003 with 5 (w of the position rows depends mostly on joints 2 and 3).
      manipulability: 200.0
trajectory_generator:
  ros__parameters:
    max_linear_speed: 1.0
    max_linear_acceleration: 4.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.308478, -0.1, 0.317747]
      duration: 1.0
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
