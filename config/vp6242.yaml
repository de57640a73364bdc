# DENSO VP6242 (robots/vp6242.urdf), full pose task, simulated plant. Start configuration
# q = [0, 0.3, 1.6, 0, 0.9, 0] rad: elbow bent, wrist bent 0.9 rad away from the wrist
# singularity (q5 = 0), every joint at least 0.3 rad from its limits.
/**:
  ros__parameters:
    robot: vp6242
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
      kt: 0.07
      ke: 0.07
      im: 0.00006
      kam: 0.00001
      gear: 0.01
      kal: 0.2
      v_max: 48.0
joint_servo:
  ros__parameters:
    initial_positions: [0.0, 0.3, 1.6, 0.0, 0.9, 0.0]
    control:
      law: computed_torque
      natural_frequency: 40.0
      damping_ratio: 1.0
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
