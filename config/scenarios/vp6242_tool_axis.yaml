# VP6242 with an axisymmetric tool (task tool_axis: the tip position and the direction of the
# tool's z axis, 5 rows): the rotation about the axis is the freedom left, used in the null space
# by the joint-limit distance of seed 001 eq. 2.61 (criterion.joint_limits; 0 gives minimum
# norm). The tool axis is joint 6's, so that freedom is joint 6 alone: it turns toward the middle
# of its ±2π range. The manipulability gradient would do nothing here: the 5-row task's w does
# not depend on q6 (turning about the tool axis changes neither the position nor the axis).
# The goal: 10 cm along -y and 5 cm down from the vp6242.yaml start, the tool tilted 0.3 rad
# more toward the base, its roll whatever the arm finds best.
/**:
  ros__parameters:
    robot: vp6242
    task: tool_axis
joint_servo:
  ros__parameters:
    # vp6242.yaml's start with the wrist rolled 2 rad: something for the criterion to undo.
    initial_positions: [0.0, 0.3, 1.6, 0.0, 0.9, 2.0]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
    criterion:
      # ∂H/∂q6 = −q6/(6·(4π)²): a gain of 1000 turns joint 6 toward 0 with a time constant of
      # about 1 s.
      joint_limits: 1000.0
trajectory_generator:
  ros__parameters:
    max_linear_speed: 1.0
    max_linear_acceleration: 4.0
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.308478, -0.1, 0.367747]
      rpy: [3.141593, 0.641593, 3.141593]
      duration: 1.0
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
