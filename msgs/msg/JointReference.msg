# Joint reference: q*, its first and second time derivatives, by joint name (acceleration may be empty).
std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] acceleration
uint32 goal_id
# header.stamp of the Cartesian reference sample this was derived from (zero when none), so
# the latency from generator to controller can be measured on one host clock.
builtin_interfaces/Time reference_stamp
