# Seed 000 §5.4, hybrid force/position control (figure 5.16's table: along the table's normal
# a natural constraint on the motion and an artificial one on the force; across it the
# reverse): the DENSO VP6242 on the DC-motor plant, its tool pointing straight down
# (q2 + q3 + q5 = π) 5 mm above a table (20 kN/m, 100 N·s/m, Coulomb friction 0.2). Run it with
#   send_goal press --force 10 --along -z --slide -0.1 0 0 --duration 5
# which asks kinematic_controller to press 10 N along −z (force controlled; x, y and the
# orientation stay position controlled), and, in contact, slides 10 cm along −x in 5 s (a mean
# of 2 cm/s), orientation held: towards the base (along +x the arm ends near its stretched
# singularity, w = 0.001, where the force wavered by 0.4 N).
# The servo runs the seed's PID on voltage at ωn = 80 rad/s, KI = 400 (as seed_admittance_push):
# its integral keeps the arm stiff under the 10 N, so the force loop sees the table's
# stiffness k and settles with 1/(k·force.gain) = 0.1 s (computed torque at ωn = 40 yields
# about a millimetre of its own under the force and the loop took seconds). The table is soft
# enough to touch at 5 mm/s (force.touch_speed): the impact then overshoots by k·v·t_r, about
# 0.3 N at a 3 ms reaction.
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
    contact:
      points: [0.285, 0.0, 0.40870]
      normals: [0.0, 0.0, 1.0]
      stiffness: [20000.0]
      damping: [100.0]
      friction: [0.2]
kinematic_controller:
  ros__parameters:
    pose_gain: 20.0
    regularisation:
      delta0: 0.0001
      w0: 0.002
    force:
      gain: 0.0005
      max_speed: 0.01
      touch_speed: 0.005
      contact_force: 1.0
      contact_timeout: 5.0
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
      force: 10.0
      along: "-z"
      slide: [-0.1, 0.0, 0.0]
      duration: 5.0
