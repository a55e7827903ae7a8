"""The cell's motion speeds: what a UR5 runs in a person-free cell, inside the ToolSpec caps.

The authors' 0.1 m/s is a conservative default, not a limit. With no person in the cell
(no collaborative operation, so ISO/TS 15066's body-region limits do not apply) a UR5 runs
linear moves at ur_rtde's moveL default of 0.25 m/s (1.2 m/s^2), a quarter of the UR5's
1 m/s tool-speed rating (Universal Robots, UR5 technical specifications), and joint moves
at about half of its 3.14 rad/s joint rating. Every number here stays under the caps of
`bt_gasket.backends.base.ToolSpec` (and robot.yaml's defaults, which the UR5 backend
enforces): moves 0.25 m/s, home 1.05, presses 0.02 m/s, slides 0.1 m/s.
"""

from __future__ import annotations

TRAVEL = 0.25  # m/s: free moves through the air (ToolSpec.max_speed, ur_rtde's moveL default)
NEAR = 0.05  # m/s: the last centimetres down to a grasp or a release, and lifting a rope
HOME = 0.5  # Home: m/s of tool speed on the twin, rad/s of joint speed on the UR5 (cap 1.05)
PRESS_CONTACT = 0.01  # m/s: the press near its expected contact (the authors' 1 cm/s)
# m above the rim where a press slows to its contact speed: a 13 mm rope lying on the
# channel's top face is the highest thing it can meet there
PRESS_SLOW_ABOVE = 0.014
SLIDE = 0.05  # m/s: a slide under its z force loop (the authors'; the loop needs it slow)
