# Tip reference streamed by trajectory_generator: X*(t), V*(t) and V'*(t), base frame.
std_msgs/Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Accel accel
# The goal this sample belongs to.
uint32 goal_id
