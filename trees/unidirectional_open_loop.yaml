# Unidirectional as the paper ran it: no verification, no recovery, no corner guarding.
# Compare with trees/unidirectional.yaml to measure what recovery is worth.
version: 1
include: [open_loop.yaml]
root:
  sequence:
    name: Unidirectional (open loop)
    children:
      - look_all: {}
      - plan: {strategy: unidirectional}
      - run_plan_open_loop: {}
      - finish_open_loop: {}
