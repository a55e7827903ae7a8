# A closed rectangle with filleted corners (a printed channel's corners are often rounded):
# 230 x 124 mm on the centreline, corner radius 20 mm, the paper's groove section; the
# perimeter is the trapezoid's (673 mm), the gasket's length.
# `bt-gasket run trees/closed_corners.yaml --channel examples/rounded_rectangle.yaml`
name: rounded_rectangle
units: mm
closed: true
centreline:
  segments:            # counter-clockwise from the start of the long side
    - line: 190
    - arc: {radius: 20, angle: 90}
    - line: 84
    - arc: {radius: 20, angle: 90}
    - line: 190
    - arc: {radius: 20, angle: 90}
    - line: 84
    - arc: {radius: 20, angle: 90}
groove_width: 12.7     # the paper's 0.5 in groove
groove_depth: 12.7
rim_height: 19.05      # 0.75 in
body_width: 34.3       # 1.35 in
