# The paper's procedure without verification or recovery: perceive before every step, then
# pick-place-press, press or slide, whatever happens. For measuring what recovery is worth.
version: 1
include: [common.yaml]
subtrees:
  do_step_open_loop:
    doc: the current step, as the paper's primitives, no checks
    tree:
      selector:
        name: do step
        children:
          - sequence:
              name: lay step
              children:
                - step_is: {op: pick_place, seat: false}
                - look: {}
                - pick_place: {}
          - sequence:
              name: pick-place-press step
              children:
                - step_is: {op: pick_place}
                - look: {}
                - pick_place: {}
                - press: {}
          - sequence:
              name: press step
              children: [{step_is: {op: press}}, {press: {}}]
          - sequence:
              name: slide step
              children: [{step_is: {op: slide}}, {slide: {}}]

  run_plan_open_loop:
    doc: every step of /plan in order; a failed step is skipped (the paper's code moved on)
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
                    - failure_is_success: {child: {do_step_open_loop: {}}}
                    - next_step: {}
          - plan_done: {}

  finish_open_loop:
    doc: a last look at the whole gasket and the verdict on it, with no re-press (the paper's
      procedure ends there)
    tree:
      sequence:
        name: finish
        children:
          - retry: {name: home again, num_failures: 2, child: {home: {}}}
          - perceive: {name: final look, what: gasket}
          - check_assembled: {}

root:
  look_all: {}
