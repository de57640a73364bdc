# Joint reference: q*, dq*/dt and d2q*/dt2 by joint name (acceleration may be empty).
std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] acceleration
uint32 goal_id
