# Unidirectional insertion (the paper's section "3 Insertion Algorithms") with perceive-act-verify
# at every step, local and global recovery, and corner guarding on the trapezoid.
# bt-gasket run trees/unidirectional.yaml --channel straight|curved|trapezoid|FILE --seed N
version: 1
include: [common.yaml]
root:
  sequence:
    name: Unidirectional
    children:
      - look_all: {}
      - selector:
          name: plan for the channel
          children:
            - sequence:
                name: closed channel
                children:
                  - channel_is: {closed: true}
                  - plan: {strategy: unidirectional, corner_guard: true}
            - plan: {strategy: unidirectional}
      - run_plan: {}
      - finish: {}
