# A user's own channel: an open S-bend, drawn as a turtle walk (lines and arcs).
# `bt-gasket run trees/binary_plus.yaml --channel examples/my_channel.yaml`
name: s_bend
units: mm
closed: false
centreline:
  segments:            # from the origin along +x; an arc's positive angle turns left
    - line: 150
    - arc: {radius: 300, angle: 35}
    - arc: {radius: 300, angle: -35}
    - line: 156.6
groove_width: 12.7     # the paper's 0.5 in groove
groove_depth: 12.7
rim_height: 19.05      # 0.75 in
body_width: 34.3       # 1.35 in
