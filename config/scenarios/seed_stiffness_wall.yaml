# Seed 000 §5.4, stiffness (compliance) control τ = Jᵀ·K*·ΔX + g(q), with a damping D* on the
# task velocity error: the DENSO VP6242 on the DC-motor plant, its tool pointing straight down
# (q2 + q3 + q5 = π) 5 mm above a stiff table (2e5 N/m, 100 N·s/m). The goal moves the
# reference 15 mm down, 10 mm into the table: at rest the tool presses with
# K*·k/(K* + k)·10 mm = 9.950 N (the springs K* = 1000 N/m and the table in series), within
# 0.5 % of K*·10 mm = 10 N. The generator's position tolerance admits the 10 mm the wall keeps
# the tool from its goal, so the goal counts as reached.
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
      law: stiffness
    cartesian:
      stiffness: [1000.0, 1000.0, 1000.0, 50.0, 50.0, 50.0]
      damping: [100.0, 100.0, 100.0, 2.0, 2.0, 2.0]
    contact:
      points: [0.285, 0.0, 0.40870]
      normals: [0.0, 0.0, 1.0]
      stiffness: [200000.0]
      damping: [100.0]
      friction: [0.2]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
trajectory_generator:
  ros__parameters:
    max_linear_speed: 0.2
    position_tolerance: 0.012
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.285029, 0.0, 0.398702]
      rpy: [3.141592653589793, 0.0, 3.141592653589793]
      duration: 1.5
