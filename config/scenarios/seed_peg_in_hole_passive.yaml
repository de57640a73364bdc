# Seed 000 §5.4's first method, passive compliance: the insertion of seed_peg_in_hole.yaml (the
# same VP6242, plate and chamfered hole, the peg 2 mm off the hole's axis) with a
# remote-centre-compliance wrist between the flange and the peg, centred at the peg's tip
# (compliance.*: 400 N/m across the tool's axis, 1e5 N/m along it) and no force loop: a pose goal
# straight down 18 mm in 12 s. On the chamfer the contact's normal pushes the tip across towards
# the axis against the wrist's lateral spring (0.8 N at 2 mm), and the peg goes in with the tip
# deflected while the flange stays on its line. The chamfers run 0.1 mm further down into the
# bore than seed_peg_in_hole.yaml's (each box moved 0.1 mm along its face): with a point for a
# tip, a chamfer ending exactly at the bore's edge leaves the tip, pulled outwards by the wrist,
# on the edge's corner, where the contact's nearest face is the plate's top.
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
      law: pid_voltage
      natural_frequency: 80.0
      ki: 400.0
    max_contact_force: 30.0
    # The remote-centre-compliance wrist: soft across the tool's axis, stiff along it.
    compliance:
      stiffness: [400.0, 400.0, 100000.0]
      damping: [4.0, 4.0, 100.0]
    contact:
      box_centers: [0.2715290, 0.0000000, 0.3957024, 0.2700290, 0.0000000, 0.4072024, 0.2836290, 0.0000000, 0.4056024, 0.3025290, 0.0000000, 0.3957024, 0.3040290, 0.0000000, 0.4072024, 0.2904290, 0.0000000, 0.4056024, 0.2870290, -0.0155000, 0.3957024, 0.2870290, -0.0170000, 0.4072024, 0.2870290, -0.0034000, 0.4056024, 0.2870290, 0.0155000, 0.3957024, 0.2870290, 0.0170000, 0.4072024, 0.2870290, 0.0034000, 0.4056024]
      box_rpy: [0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, -0.7853982, 3.1415927, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, -0.7853982, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, -0.0000000, -0.7853982, -1.5707963, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, 0.0000000, -0.7853982, 1.5707963]
      box_sizes: [0.0300000, 0.0610000, 0.0200000, 0.0270000, 0.0610000, 0.0030000, 0.0042426, 0.0610000, 0.0042426, 0.0300000, 0.0610000, 0.0200000, 0.0270000, 0.0610000, 0.0030000, 0.0042426, 0.0610000, 0.0042426, 0.0610000, 0.0300000, 0.0200000, 0.0610000, 0.0270000, 0.0030000, 0.0042426, 0.0610000, 0.0042426, 0.0610000, 0.0300000, 0.0200000, 0.0610000, 0.0270000, 0.0030000, 0.0042426, 0.0610000, 0.0042426]
      box_stiffness: [200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0, 200000.0]
      box_damping: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
      box_friction: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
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
send_goal:
  ros__parameters:
    goal:
      kind: pose
      position: [0.285029, 0.0, 0.395702]
      rpy: [3.141593, 0.0, 3.141593]
      duration: 12.0
