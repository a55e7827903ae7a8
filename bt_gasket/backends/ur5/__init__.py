"""The robot backend: ur_rtde control, the Robotiq gripper, the safety envelope, the dry run."""
