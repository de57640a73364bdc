# A hybrid force/position goal for kinematic_controller (seed 000 §5.4). In the task frame {T}
# (its orientation given in the base frame) each axis x, y, z, rx, ry, rz is either position
# controlled (it follows the Cartesian reference: an artificial constraint on the motion) or
# force controlled (the tool exerts the wrench's component along it: an artificial constraint
# on the force). A goal replaces the running one; RELEASE ends it and holds where the tool is.
uint8 PRESS=0
uint8 RELEASE=1

# header.stamp identifies the goal in ForceStatus.goal_stamp.
std_msgs/Header header
uint8 command
geometry_msgs/Quaternion frame_orientation
# Six values, x y z rx ry rz of the task frame: true = position, false = force controlled.
bool[] position_axes
# What the tool should exert on its environment, in the task frame (N, N m); the components
# on position-controlled axes must be zero.
geometry_msgs/Wrench wrench
# Abort when the tool has not touched anything within this time (s); 0: the controller's
# force.contact_timeout.
float64 contact_timeout
# How far along the force setpoint the tool may move before it can touch anything (m): that
# far it approaches at up to force.max_speed, then at force.touch_speed; 0: all the way at the
# touch speed.
float64 approach_distance
