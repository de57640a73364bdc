# Seed 000 §5.4, figure 5.16's insertion: the natural constraints of a peg in its hole are no
# motion across the hole's axis and no rotation about the cross axes; the artificial ones are
# a position (a speed) along the axis and zero force across it. The DENSO VP6242 on the
# DC-motor plant (PID on voltage, as seed_hybrid_polish), its tool pointing straight down: the
# tool point is the peg's tip, 5 mm above a plate (12 boxes, 2e5 N/m, friction 0.1) with a
# square hole of 0.5 mm clearance either side of its axis, chamfered 3 mm at 45°; the hole's
# axis is at x = 0.287029, 2 mm from the peg (x = 0.285029), so the peg lands on the chamfer.
# The goal (send_goal press --comply x,y,rx,ry --slide 0 0 -0.018 --duration 12): x and y comply
# (force controlled at 0 N), rx and ry too (0 N·m: the seed's zero moments about the cross axes;
# the simulated contacts act at the tool point, so they never load them), z and rz are position
# controlled; the peg goes down 18 mm in 12 s (a quintic, at most 2.8 mm/s), 10 mm into the
# hole. On the 45° chamfer the force loop
# moves it across at the descent speed, which takes a lateral force of v/force.gain, at most
# 2.8 mm/s / 5e-4 m/s/N = 5.6 N; the servo's max_contact_force (30 N) is the safety bound. While
# the force goal runs, the generator judges the insertion on z only (force_status tells it the
# force-controlled axes), so the peg's move across its path to the hole does not count.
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
    contact:
      box_centers: [0.2715290, 0.0000000, 0.3957024, 0.2700290, 0.0000000, 0.4072024, 0.2835290, 0.0000000, 0.4057024, 0.3025290, 0.0000000, 0.3957024, 0.3040290, 0.0000000, 0.4072024, 0.2905290, 0.0000000, 0.4057024, 0.2870290, -0.0155000, 0.3957024, 0.2870290, -0.0170000, 0.4072024, 0.2870290, -0.0035000, 0.4057024, 0.2870290, 0.0155000, 0.3957024, 0.2870290, 0.0170000, 0.4072024, 0.2870290, 0.0035000, 0.4057024]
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
    force:
      gain: 0.0005
      max_speed: 0.01
trajectory_generator:
  ros__parameters:
    max_linear_speed: 0.2
manipulability_monitor:
  ros__parameters:
    warn_threshold: 0.001
send_goal:
  ros__parameters:
    goal:
      kind: press
      comply: "x,y,rx,ry"
      slide: [0.0, 0.0, -0.018]
      duration: 12.0
