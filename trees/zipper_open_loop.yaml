# The anchored zipper without verification or recovery, for measuring what recovery is worth
# on it (compare trees/zipper.yaml).
version: 1
include: [open_loop.yaml]
root:
  sequence:
    name: Zipper (open loop)
    children:
      - look_all: {}
      - plan: {strategy: zipper}
      - run_plan_open_loop: {}
      - finish_open_loop: {}
