# Progress and outcome of one goal sent to trajectory_generator.
uint8 ACCEPTED=1
uint8 EXECUTING=2
uint8 REACHED=3
uint8 ABORTED=4
uint8 REJECTED=5
# Canceled through the MoveTo action: stopped on its path and held.
uint8 CANCELED=6

std_msgs/Header header
# header.stamp of the goal message this status answers, so a sender can find its own goal.
builtin_interfaces/Time goal_stamp
uint32 goal_id
uint8 state
# 0 at the start of the motion, 1 at its planned end.
float64 progress
# Tip error on the task rows: position (m), orientation (rad).
float64 position_error
float64 orientation_error
# The time scale of the motion (1: on its planned timeline; below 1: slowed to stay within
# the joint limits; progress counts the slowed time); on EXECUTING, the smallest since the
# previous answer.
float64 time_scale
# Why a goal was rejected or aborted; empty otherwise.
string reason
