"""The UR arm's model, shared by the robot's envelope and the twin's arm: kinematics, cell, checks.

Pure numpy (no MuJoCo, no ur_rtde), so both backend packages build on it without knowing
each other: `kinematics` (the DH table, forward and inverse kinematics, manipulability),
`cell` (capsules and boxes for collision) and `checks` (a target's joint-space check).
"""
