# Progress of the force goal running in kinematic_controller, on each change of state and at
# the controller's feedback rate while one runs.
uint8 SEEKING=1
uint8 IN_CONTACT=2
uint8 RELEASED=3
uint8 ABORTED=4
uint8 REJECTED=5

std_msgs/Header header
# header.stamp of the ForceGoal this status answers.
builtin_interfaces/Time goal_stamp
uint8 state
# The wrench the tool exerts, in the task frame, as the wrist sensor measured it.
geometry_msgs/Wrench wrench
# The largest |setpoint - exerted| over the force-controlled axes (N or N m).
float64 force_error
# Why a goal was rejected or aborted; empty otherwise.
string reason
# The answered goal's task frame and selection (six values, true = position controlled), so
# that trajectory_generator judges its goals on the position-controlled axes only while the
# force goal runs.
geometry_msgs/Quaternion frame_orientation
bool[] position_axes
# The pose the controller holds the tool to (base frame), with the force loop's position along
# the force axes: what a following pose goal starts from (a slide keeps its orientation). All
# zeros until the controller has applied the goal once.
geometry_msgs/Pose reference_pose
