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
# kinematic_controller: the share s of the reference's speed it can follow within the joint
# limits and the singularity slow-down (1 = all of it); the generator slows its time by it.
float64 time_scale
# joint_servo: the largest |q* - q| of the last status period (rad or m) and the share of the
# last second some joint spent at its voltage or current limit.
float64 tracking_error
float64 saturation
# Each is NaN from a node that does not measure it.
