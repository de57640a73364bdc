# Seed 000 §5.4, the impedance law in the servo (torque level, on the DC-motor plant of the
# VP6242): τ = Jᵀ·[τ_RX + M_X·Ẍ* + M_X·M*⁻¹·(D*·ė + K*·e) + (M_X·M*⁻¹ − I)·F] imposes
# M*·ë + D*·ė + K*·e = F on the tool. M* 2 kg, K* 500 N/m, critically damped (D* = 2·√(K*·M*) =
# 63.2456 N·s/m) on the translations, stiff rotations. A 5 N push along +y of the base
# (external_wrench): the tool gives F/K* = 10 mm along the critically damped step, 2 % settled
# at ω·t = 5.8335, ω = √(K*/M*): 0.369 s. The controller holds the pose; the servo's law alone
# yields.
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
      mass: [2.0, 2.0, 2.0, 0.05, 0.05, 0.05]
      damping: [63.2456, 63.2456, 63.2456, 2.0, 2.0, 2.0]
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
      duration: 2.0
