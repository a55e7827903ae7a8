# Binary+ as the paper ran it: no verification, no recovery, no corner guarding.
# Compare with trees/binary_plus.yaml to measure what recovery is worth.
version: 1
include: [open_loop.yaml]
root:
  sequence:
    name: Binary+ (open loop)
    children:
      - look_all: {}
      - plan: {strategy: binary_plus}
      - run_plan_open_loop: {}
      - finish_open_loop: {}
