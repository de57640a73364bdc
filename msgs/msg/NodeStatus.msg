# Health of one node of the suite, published at a low rate.
uint8 OK=0
uint8 NEAR_SINGULARITY=1
uint8 VELOCITY_LIMITED=2
uint8 JOINT_LIMIT=3
uint8 STALE_INPUT=4
uint8 FAULT=5

std_msgs/Header header
uint8 code
string message
# Yoshikawa manipulability of the task Jacobian at the commanded configuration.
float64 manipulability
