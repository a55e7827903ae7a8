# Binary search as the paper ran it: no verification, no recovery, no corner guarding.
# Compare with trees/binary.yaml to measure what recovery is worth.
version: 1
include: [open_loop.yaml]
root:
  sequence:
    name: Binary search (open loop)
    children:
      - look_all: {}
      - plan: {strategy: binary}
      - run_plan_open_loop: {}
      - finish_open_loop: {}
