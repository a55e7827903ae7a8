# Shared subtrees of the strategy trees: perceive-act-verify for each kind of plan step,
# local recovery (press again, re-grasp, re-place) and global recovery (re-perceive, re-plan).
# The strategies differ only in their `plan:` node; see docs/strategies.md and docs/recovery.md.
version: 1
subtrees:
  look_all:
    doc: clear the camera's view, then perceive channel and gasket (the channel once only); a
      gasket running out of the image is brought back into view (into_view) before a partial
      one is accepted
    tree:
      sequence:
        name: look at all
        children:
          - retry: {name: home again, num_failures: 2, child: {home: {}}}
          - selector:
              name: perceive
              children:
                - perceive: {}
                - perceive: {name: perceive gasket, what: gasket}
                - into_view: {}
                - perceive: {name: perceive partial gasket, what: gasket, min_visible: 0.6}
                - failure_is_success:
                    name: keep the last estimate
                    child: {perceive: {name: perceive again, what: gasket}}

  into_view:
    doc: when the gasket runs out of the camera's image (/last_failure gasket_out_of_view),
      look at the part in view, pick it just inside the edge it leaves by and lay it further
      in (the hidden stretch trails after it), then look again for the whole of it; twice at
      most (a long hidden stretch may need two lay-downs)
    tree:
      retry:
        name: bring it into view
        num_failures: 2
        child:
          sequence:
            name: into view
            children:
              - failure_is: {code: gasket_out_of_view}
              - perceive: {name: perceive what is in view, what: gasket, min_visible: 0.2}
              - bring_into_view: {}
              - clear_view: {name: clear the view again}
              - perceive: {name: perceive gasket brought in, what: gasket}

  look:
    doc: clear the channel and the gasket from the camera's view at the nearest pose (no trip
      home), then perceive the gasket (the channel is fixed); one that runs out of the image is
      brought back into view (into_view), failing that accepted partly out of view there
      (the fixed camera sees no more of it from home); failing that, from home, accept
      a gasket partly out of view, or keep the last estimate, rather than stop
    tree:
      selector:
        name: look
        children:
          - sequence:
              name: look from nearby
              children:
                - clear_view: {}
                - selector:
                    name: perceive nearby
                    children:
                      - perceive: {name: perceive gasket nearby, what: gasket}
                      - into_view: {}
                      - sequence:
                          name: partly out of the image
                          children:
                            - failure_is: {code: gasket_out_of_view}
                            - perceive: {name: perceive partial gasket nearby, what: gasket,
                                         min_visible: 0.6}
          - sequence:
              name: look from home
              children:
                - retry: {name: home again, num_failures: 2, child: {home: {}}}
                - selector:
                    name: perceive gasket
                    children:
                      - perceive: {what: gasket}
                      - perceive: {name: perceive partial gasket, what: gasket,
                                   min_visible: 0.6}
                      - failure_is_success:
                          name: keep the last estimate
                          child: {perceive: {name: perceive again, what: gasket}}

  wall_escape:
    doc: ways out of a wall-blocked pick (/last_failure wall_blocked), gentlest first - the
      jaws turned to lie along the wall, a narrower opening, the pads tight to the wall, the
      rope rolled off the wall with the closed jaws (twice, looking after each), the rope
      picked further along and re-laid, and last (a rope snug along the wall its whole length,
      where none of those finds a pick) the rope slid along the channel by its nearer end and
      out past the channel's end, which pulls it taut off an arc's inner wall (a point between
      the jaws and that end slid only until it clears the channel's end; not again within 4 cm
      of a place where a slide already left the pick wall-blocked); each then picks
      again, and presses the point before
      the jaws lift (a rope released beside the wall springs back to it). Within 4 cm of a
      place where rolls already left the pick wall-blocked in this run (a rope along an arc
      barely rolls) the re-lay is tried before the rolls; the rolls still follow if it fails,
      as they are then the only move that changes the rope
    tree:
      sequence:
        name: off the wall
        children:
          - failure_is: {code: wall_blocked}
          - selector:
              name: ways out of the wall
              children:
                - place_press: {name: pick at another yaw, low_carry: false, yaw_offsets: [0, 30, -30, 55, -55]}
                - place_press: {name: pick narrower, low_carry: false, jaw_opening: 0.03,
                                yaw_offsets: [0, 30, -30, 55, -55]}
                - place_press: {name: pick tight to the wall, low_carry: false,
                                wall_margin: 0.0015, rope_clearance: 0.001,
                                yaw_offsets: [0, 30, -30, 55, -55]}
                - sequence:
                    name: re-lay first where rolls failed
                    children:
                      - tried_in_vain: {what: roll, within: 0.04}
                      - relay: {name: re-lay first, wall_margin: 0.0015, rope_clearance: 0.001}
                      - look: {}
                      - place_press: {name: pick after re-laying first, low_carry: false,
                                      wall_margin: 0.0015, rope_clearance: 0.001,
                                      yaw_offsets: [0, 30, -30, 55, -55]}
                - sequence:
                    name: roll it off the wall
                    children:
                      - roll_off_wall: {}
                      - look: {}
                      - roll_off_wall: {name: roll off again}
                      - look: {}
                      - selector:
                          name: pick after rolling, or note they were in vain
                          children:
                            - place_press: {name: pick after rolling, low_carry: false,
                                            wall_margin: 0.0015, rope_clearance: 0.001,
                                            yaw_offsets: [0, 30, -30, 55, -55]}
                            - note_in_vain: {what: roll}
                - sequence:
                    name: re-lay it
                    children:
                      - relay: {wall_margin: 0.0015, rope_clearance: 0.001}
                      - look: {}
                      - place_press: {name: pick after re-laying, low_carry: false,
                                      wall_margin: 0.0015, rope_clearance: 0.001,
                                      yaw_offsets: [0, 30, -30, 55, -55]}
                - sequence:
                    name: slide it out by its end
                    children:
                      - inverter:
                          name: not slid in vain here
                          child: {tried_in_vain: {name: slid in vain here, what: drag}}
                      - drag_along: {}
                      - look: {}
                      - selector:
                          name: pick after sliding, or note it was in vain
                          children:
                            - place_press: {name: pick after sliding, low_carry: false,
                                            wall_margin: 0.0015, rope_clearance: 0.001,
                                            yaw_offsets: [0, 30, -30, 55, -55]}
                            - note_in_vain: {name: note the slide in vain, what: drag}

  pick:
    doc: pick the gasket at s and lay it at s with the place skill given (re-grasp on a
      miss); a pick the wall blocks takes a way out of the wall
    params: {place: {pick_place: {skip_if_aligned: true}}}
    tree:
      selector:
        name: pick
        children:
          - retry:
              name: re-grasp
              num_failures: 3
              child: $place
          - wall_escape: {}

  press_and_verify:
    doc: press the current point, look again, and check it by press depth and by vision
    tree:
      sequence:
        name: press and verify
        children:
          - press: {}
          - look: {}
          - check_seated: {}

  local_recovery:
    doc: fit the fix to the fault on /last_failure; escalate through the round robin
    tree:
      selector:
        name: local recovery
        children:
          - sequence:
              name: re-place a misaligned point
              children:
                - failure_is: {code: [misaligned, no_gasket, press_failed]}
                - look: {}
                - selector:
                    name: re-pick
                    children:
                      - retry: {name: re-grasp, num_failures: 2,
                                child: {pick_place: {skip_if_aligned: true}}}
                      - wall_escape: {}
          - sequence:
              name: off a lip
              children:
                - failure_is: {code: off_centre}
                - nudge: {}
          - round_robin:
              name: escalate
              wrap_around: false
              children:
                - press: {name: press beside (+), offset: 0.012}
                - press: {name: press beside (-), offset: -0.012}
                - nudge: {name: nudge into the mouth}
                - sequence:
                    name: re-place
                    children:
                      - look: {}
                      - selector:
                          name: re-pick
                          children:
                            - retry: {name: re-grasp, num_failures: 2, child: {pick_place: {}}}
                            - wall_escape: {}

  seat_point:
    doc: press and verify, with bounded local recovery between tries
    tree:
      recovery:
        name: seat point
        number_of_retries: 3
        children:
          - press_and_verify: {}
          - local_recovery: {}

  place_point:
    doc: look, pick the gasket at s (re-grasp on a miss), lay it in the channel at s and press
      it there before the jaws lift (a rope released at the mouth can spring off it and lie
      along the wall, where no pick reaches it), seat it (a press after the jaws lift, as a rope
      seated under the closed jaws can still spring back onto the mouth as they open, lift)
    tree:
      sequence:
        name: place point
        children:
          - look: {}
          - pick: {place: {place_press: {skip_if_aligned: true, low_carry: false}}}
          - seat_point: {}

  lay_point:
    doc: look, pick the gasket at s (re-grasp on a miss) and lay it at s; the plan's next
      steps slide it in and press it (the zipper)
    tree:
      sequence:
        name: lay point
        children:
          - look: {}
          - pick: {}

  shift_point:
    doc: as place_point, but shift the gasket low across (near finished corners)
    tree:
      sequence:
        name: shift point
        children:
          - look: {}
          - retry:
              name: re-grasp
              num_failures: 3
              child: {shift_place: {skip_if_aligned: true}}
          - seat_point: {}

  do_step:
    doc: run the plan's current step with the subtree of its kind
    tree:
      selector:
        name: do step
        children:
          - sequence:
              name: shift-place step
              children: [{step_is: {op: pick_place, shift: true}}, {shift_point: {}}]
          - sequence:
              name: lay step
              children: [{step_is: {op: pick_place, seat: false}}, {lay_point: {}}]
          - sequence:
              name: pick-place step
              children: [{step_is: {op: pick_place}}, {place_point: {}}]
          - sequence:
              name: press step
              children:
                - step_is: {op: press}
                - selector:
                    name: press unless seated
                    children:
                      - check_seated: {name: seated already, point: step}
                      - seat_point: {}
          - sequence:
              name: slide step
              children: [{step_is: {op: slide}}, {slide: {}}]

  global_recovery:
    doc: re-perceive the whole scene; re-place what came out, drop a step failing twice
    tree:
      sequence:
        name: global recovery
        children:
          - look_all: {}
          - replan: {}

  run_plan:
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
                              children: [{do_step: {}}, {next_step: {}}]
                          - global_recovery: {}
          - plan_done: {}

  verify_assembled:
    doc: the final verdict; when it fails on a stretch standing proud of the rim (lying on the
      mouth, not pressed in), press and slide that stretch in, look again and check once more
    tree:
      selector:
        name: assembled or re-press
        children:
          - check_assembled: {}
          - sequence:
              name: re-press what stands proud
              children:
                - plan_reseat: {}
                - run_plan: {}
                - retry: {name: home again, num_failures: 2, child: {home: {}}}
                - perceive: {name: last look, what: gasket}
                - check_assembled: {name: check assembled again}

  finish:
    doc: a last look at the whole gasket, and the verdict on it (the final state is scored)
    tree:
      sequence:
        name: finish
        children:
          - retry: {name: home again, num_failures: 2, child: {home: {}}}
          - perceive: {name: final look, what: gasket}
          - verify_assembled: {}

# Run alone, this file only looks once (home, perceive): a quick check of camera and perception.
root:
  look_all: {}
