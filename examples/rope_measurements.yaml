# Readings of a rope gasket for `bt-gasket calibrate-rope examples/rope_measurements.yaml -o rope.yaml`.
# docs/twin.md, "Calibrating the rope", says how to take each one with a ruler, a pin and a
# kitchen scale. The paper's gasket is 26.5 in of 0.5 in braided nylon rope, 65 g; nobody has
# measured its droop, bend or press-in force, so the readings below are the ones the twin's
# default rope gives (its 20 cm droop matches a hand droop test of such a rope, 10-15 cm):
# replace them with your own. Every section is optional; a setting not measured keeps its default.
rope:                      # a length of it on the ruler and the kitchen scale (its weight per metre)
  length_cm: 67.31
  mass_g: 65
droop:                     # clamped level, this much overhanging; the tip's drop below the clamp
  - {overhang_cm: 10, drop_cm: 1.12}
  - {overhang_cm: 15, drop_cm: 5.04}
  - {overhang_cm: 20, drop_cm: 12.09}
pin_bend:                  # bent round a pin, held, released on a smooth table
  pin_diameter_mm: 12.7
  bend_deg: 106            # the trapezoid's corner
  hold_s: 5
  residual_deg: 80.3       # the bend left once it stopped moving (0: springs back straight)
press_in:                  # a straight piece pressed evenly into a printed groove on the scale
  groove_width_mm: 12.7
  piece_length_cm: 10
  force_n: 0.205           # the steady reading while it slides in, before it bottoms
