# The planar 3R with joint limits of ±2.6 rad (robots/planar3r_limited.urdf, relative to the
# repository's root: run from there), otherwise config/planar3r.yaml.
# Planar 3R of the seeds (robots/planar3r.urdf), simulated plant. Start configuration
# q = [20°, 30°, 20°] (the seed's obstacle example): w = 0.81 for the (x, y) task (far from
# the fold q2 = ±180°), every joint far inside its ±2π limits.
/**:
  ros__parameters:
    robot: planar3r
    urdf_file: robots/planar3r_limited.urdf
    task: planar_position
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
    initial_positions: [0.3490658504, 0.5235987756, 0.3490658504]
    control:
      law: computed_torque
      natural_frequency: 40.0
      damping_ratio: 1.0
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.001
      w0: 0.05
trajectory_generator:
  ros__parameters:
    max_linear_speed: 1.0
    max_linear_acceleration: 3.0
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.05
