# Franka Panda (robots/panda.urdf), full pose task with one redundant joint, simulated plant.
# Start configuration: the usual "ready" pose q = [0, -0.785, 0, -2.356, 0, 1.571, 0.785].
# The null space keeps the joints near the middle of their ranges (seed 001 eq. 2.61-2.62).
/**:
  ros__parameters:
    robot: panda
    task: pose
    # The drives (seed 000 §5.3), under /** so that the servo, the controller and the
    # generator derive the same speed and acceleration limits from them. No seed or robot
    # datasheet gives these numbers: they are this project's estimates of the size of 24-48 V
    # brushed DC servo motors of 100-200 W
    # (armature resistance about 1 ohm, inductance about 0.5 mH, Kt = Ke about 0.07 N·m/A,
    # rotor inertia about 6e-5 kg·m²) behind 1:100 gears. One value applies to every joint;
    # a list gives one per joint.
    plant: dc_motor
    motor:
      ra: 1.2
      la: 0.0006
      kt: [0.1, 0.1, 0.1, 0.1, 0.07, 0.07, 0.07]
      ke: [0.1, 0.1, 0.1, 0.1, 0.07, 0.07, 0.07]
      im: 0.00006
      kam: 0.00001
      gear: 0.01
      kal: 0.2
      v_max: 48.0
joint_servo:
  ros__parameters:
    initial_positions: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
    control:
      law: computed_torque
      natural_frequency: 40.0
      damping_ratio: 1.0
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    criterion:
      joint_limits: 5.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
trajectory_generator:
  ros__parameters:
    max_linear_speed: 0.2
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
