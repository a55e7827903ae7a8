"""The cell's motion speeds: what a UR5 runs in a person-free cell, inside the ToolSpec caps.

The authors' 0.1 m/s is a conservative default, not a limit. With no person in the cell
(no collaborative operation, so ISO/TS 15066's body-region limits do not apply; the cell is
fenced or the robot stops when someone enters) a UR5 may run free moves at half its 1 m/s
tool-speed rating (Universal Robots, UR5 technical specifications): 0.5 m/s, with ur_rtde's
moveL default acceleration of 1.2 m/s^2, so a move reaches that speed only after 10 cm and
most moves of this cell (5-30 cm) stay in their ramps. Joint moves (Home) run at about a
third of the 3.14 rad/s joint rating (robot.yaml's max_joint_speed 1.05 rad/s). Everything
near contact keeps its slow speed: the last centimetres to a grasp or release, lifting a
rope, a press near its expected contact and a slide under force; both feel for the rope at
1 cm/s only from PRESS_SLOW_ABOVE, where a rope resting on the mouth could first be met. A
rope carried at 0.5 m/s is checked by the outcomes of the development seeds (docs/results.md,
"Open channels, sixth stop").
Every number here stays under the caps of `bt_gasket.backends.base.ToolSpec` (and
robot.yaml's defaults, which the UR5 backend enforces): moves 0.5 m/s, home 0.5 m/s,
presses 0.02 m/s, slides 0.1 m/s.
"""

from __future__ import annotations

TRAVEL = 0.5  # m/s: free moves through the air (ToolSpec.max_speed, robot.yaml's max_speed)
NEAR = 0.05  # m/s: the last centimetres down to a grasp or a release, and lifting a rope
# Home: tool speed, m/s, on both backends (the UR5's moveJ is timed to match it), capped by
# robot.yaml's limits.max_speed (0.5 m/s by default), which the UR5 backend enforces
HOME = 0.5
PRESS_CONTACT = 0.01  # m/s: the press near its expected contact (the authors' 1 cm/s)
# m above the rim where a press slows to its contact speed: the top of a 13 mm rope resting
# on the 12.7 mm mouth is at about rim + 8 mm, and on the curved channel's mouth the twin's
# presses met it up to rim + 9.5 mm (at 9 mm those were met at the 5 cm/s approach and peaked
# at up to 55 N instead of 40-45 N), so the slow part starts 1.5 mm above that. One lying on
# the channel's top face, at rim + 13 mm, is met fast and stops the press with its force: a
# re-place, not a seat, is due there.
PRESS_SLOW_ABOVE = 0.011
# m above the rim above which the tool may move sideways (a look's move out of the view goes
# straight from there, on one line, to the look pose): the highest rope top, one lying on the
# channel's top face, is at rim + 13 mm, and the jaws' tips are the TCP
CLEAR_ABOVE_RIM = 0.025
SLIDE = 0.1  # m/s: a slide under its z force loop (ToolSpec.max_slide_speed; authors' 0.05)
