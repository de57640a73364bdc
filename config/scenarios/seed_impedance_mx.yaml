# Seed 000 §5.4, the simplified impedance law in the servo (M* = M_X(q), torque level, the
# VP6242 on the DC-motor plant): τ = Jᵀ·[τ_RX + M_X·Ẍ* + D*·ė + K*·e + (K_fd − I)·F], closed
# loop M_X·ë + D*·ė + K*·e = K_fd·F. K* 500 N/m, D* 60 N·s/m, K_fd 0.5 on the translations, stiff
# rotations. A 5 N push along +y of the base: the tool gives K_fd·F/K* = 5 mm at rest. M_X here
# carries the drives' rotor inertias (tens of kg at the tool), so the response is slow and
# depends on the pose.
/**:
  ros__parameters:
    robot: vp6242
    task: pose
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
    initial_positions: [0.0, 0.3, 1.6, 0.0, 1.2415926536, 0.0]
    control:
      law: impedance
    cartesian:
      force_gain: [0.5, 0.5, 0.5, 1.0, 1.0, 1.0]
      damping: [60.0, 60.0, 60.0, 2.0, 2.0, 2.0]
      stiffness: [500.0, 500.0, 500.0, 50.0, 50.0, 50.0]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
send_goal:
  ros__parameters:
    goal:
      kind: push
      wrench: [0.0, 5.0, 0.0, 0.0, 0.0, 0.0]
      duration: 4.0
