# Admittance, active compliance on a position-controlled arm (as ros2_controllers'
# admittance_controller; the seed's own §5.4 impedance laws run in the servo: seed_impedance_full,
# seed_impedance_mx, seed_impedance_low_speed): the planar 3R at
# rest at q = [20°, 30°, 20°] on the DC-motor plant; a 5 N push on the tool (external_wrench,
# streamed by the test) is measured by the servo's wrist sensor (wrench) and turned by the
# controller's admittance M*·ẍ + D*·ẋ + K*·x = F (M* 2 kg, K* 500 N/m, critically damped:
# D* = 2·√(K*·M*) = 63.2456 N·s/m) into an offset of the held pose: F/K* = 10 mm at rest.
# The servo runs the seed's PID on voltage at ωn = 80 rad/s, KI = 400: its integral removes the
# position loop's own steady error under the push (computed torque at ωn = 40 yields 2.2 mm more
# to 5 N), so the admittance alone sets how far the tool gives; at ωn = 40, KI = 100 it did too
# but overshot 2.5 % and settled 36 % late, and KI = 300 at ωn = 40 was unstable.
/**:
  ros__parameters:
    robot: planar3r
    task: planar_position
joint_servo:
  ros__parameters:
    initial_positions: [0.3490658504, 0.5235987756, 0.3490658504]
    control:
      law: pid_voltage
      natural_frequency: 80.0
      ki: 400.0
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    admittance:
      mass: [2.0, 2.0, 2.0, 0.05, 0.05, 0.05]
      damping: [63.2456, 63.2456, 63.2456, 1.0, 1.0, 1.0]
      stiffness: [500.0, 500.0, 500.0, 5.0, 5.0, 5.0]
send_goal:
  ros__parameters:
    # scenario.sh: a 5 N push along +y of the base for 3 s (streamed on external_wrench), then
    # 2 s of recording while the tool returns.
    goal:
      kind: push
      wrench: [0.0, 5.0, 0.0, 0.0, 0.0, 0.0]
      duration: 3.0
