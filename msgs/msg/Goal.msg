# A goal for trajectory_generator with everything a caller may fix: either a tip pose or a
# joint configuration, and the duration. /goal_pose (geometry_msgs/PoseStamped) and
# /goal_joints (sensor_msgs/JointState) carry the same goals for standard tools.
uint8 POSE=0
uint8 JOINTS=1
# The tip pose, reached by a joint-space quintic to a configuration the generator solves for
# (seed 000 §5.1): the tip's path is no straight line.
uint8 POSE_JOINT_SPACE=2

# header.stamp identifies the goal in GoalStatus.goal_stamp; header.frame_id as in PoseStamped.
std_msgs/Header header
uint8 kind
geometry_msgs/Pose pose
string[] joint_names
float64[] joint_positions
# Seconds; 0 lets the generator derive it from its speed limits.
float64 duration
