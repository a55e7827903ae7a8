# The anchored zipper (ours, for the closed trapezoid; docs/strategies.md): lay first the
# gasket point that needs the least turn to reach the long side's middle, then walk outward
# every 10 cm (and just past each corner), sliding each new stretch in from the seated part
# and pressing it. Perceive-act-verify at every step; a point that fails is pressed again and
# beside it, never re-placed, and a point that still fails gives up the rest of its arm
# instead of a global re-plan: on the twin, re-placing round a corner drags out what is
# already seated. The plan ends with slides along the anchor's side. An
# anchor that will not hold is re-planned from a fresh look (nothing is seated yet).
# bt-gasket run trees/zipper.yaml --channel trapezoid --seed N
version: 1
include: [common.yaml]
subtrees:
  seat_gently:
    doc: press and verify; on a miss press again and beside, but never re-grasp, so the
      seated stretch behind the point is not pulled
    tree:
      recovery:
        name: seat gently
        number_of_retries: 2
        children:
          - press_and_verify: {}
          - round_robin:
              name: press again
              wrap_around: true
              children:
                - press: {name: press beside (+), offset: 0.012}
                - press: {name: press beside (-), offset: -0.012}

  zip_step:
    doc: the current step; the anchor is placed with full local recovery, later points are
      laid, slid in and pressed without re-placing
    tree:
      selector:
        name: zip step
        children:
          - sequence:
              name: lay step
              children: [{step_is: {op: pick_place, seat: false}}, {lay_point: {}}]
          - sequence:
              name: anchor step
              children: [{step_is: {op: pick_place}}, {place_point: {}}]
          - sequence:
              name: press step
              children: [{step_is: {op: press}}, {seat_gently: {}}]
          - sequence:
              name: slide step
              children: [{step_is: {op: slide}}, {slide: {}}]

  run_zip:
    doc: every step of /plan in order; a step that fails its local recovery gives up the rest
      of its arm (no global re-plan), keeping what is seated
    tree:
      selector:
        name: zip the plan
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
                        name: step or give up the arm
                        children:
                          - sequence:
                              name: step
                              children: [{zip_step: {}}, {next_step: {}}]
                          - next_step: {name: give up the arm, section: true}
          - plan_done: {}
root:
  sequence:
    name: Zipper
    children:
      - look_all: {}
      - retry:
          name: "anchor (nothing is seated yet: a failed one costs a fresh look and plan)"
          num_failures: 4
          child:
            sequence:
              name: plan and anchor
              children:
                - look_all: {}
                - plan: {strategy: zipper}
                - zip_step: {}
                - next_step: {}
      - run_zip: {}
      - finish: {}
