# Corners first-flanks (ours, for closed channels of any number of sides; docs/strategies.md):
# lay the longest side from its middle, then every further side from a seated corner: its
# flank 20 mm past the corner, the neighbour's flank pressed again, then the corner laid with
# the tool over it and pressed before the tool lifts. After each corner a fresh look checks
# the corner and both flanks (vision) and the corner press's depth; what came out is pressed
# again, a bounded number of times, before the next side. Slides stay between a side's
# flanks (never through a corner). Perceive-act-verify at every step; a step that fails its
# local recovery gets the global re-plan.
# bt-gasket run trees/closed_corners.yaml --channel trapezoid|examples/rounded_rectangle.yaml
version: 1
include: [common.yaml]
subtrees:
  seat_corner:
    doc: lay the corner with the tool over it and press before lifting (re-grasp on a miss),
      then look and check corner and flanks; re-press what came out, at most three times
    tree:
      sequence:
        name: seat corner
        children:
          - look: {}
          - retry: {name: re-grasp, num_failures: 3, child: {place_press: {skip_if_aligned: false}}}
          - recovery:
              name: corner seated
              number_of_retries: 3
              children:
                - sequence:
                    name: verify corner
                    children: [{look: {}}, {check_corner: {}}]
                - reseat_corner: {}

  corner_do_step:
    doc: the current step; a pick-place on a corner is seated by seat_corner, the rest as
      in every tree (common.yaml's do_step)
    tree:
      selector:
        name: corner or step
        children:
          - sequence:
              name: corner step
              children: [{step_is: {op: pick_place}}, {at_corner: {}}, {seat_corner: {}}]
          - sequence:
              name: corner press step
              children:
                - step_is: {op: press}
                - at_corner: {}
                - press: {name: press the corner, corner_clearance: 0.0}
          - do_step: {}

  run_corners:
    doc: every step of /plan in order; a step that fails its local recovery gets a re-plan
    tree:
      selector:
        name: run the plan
        children:
          - repeat:
              name: each step
              num_success: -1
              child:
                sequence:
                  name: next step
                  children:
                    - inverter: {name: steps left, child: {plan_done: {}}}
                    - selector:
                        name: step or re-plan
                        children:
                          - sequence:
                              name: step
                              children: [{corner_do_step: {}}, {next_step: {}}]
                          - global_recovery: {}
          - plan_done: {}

root:
  sequence:
    name: Closed corners
    children:
      - look_all: {}
      - selector:
          name: plan for the channel
          children:
            - sequence:
                name: closed channel
                children:
                  - channel_is: {closed: true}
                  - plan: {strategy: corners}
            - plan: {strategy: binary_plus}
      - run_corners: {}
      - finish: {}
