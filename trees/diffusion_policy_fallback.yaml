# The Diffusion Policy with a procedural safety net (a method none of the paper's anchors
# has): the learned policy runs as a skill; when it stalls (the gasket perceived in no more of
# the channel for stall_time s) or ends with the gasket not assembled, the tree falls back to
# Binary+ from what is seated: it re-perceives, plans, and every pick-place whose point is
# already aligned is skipped (skip_if_aligned), so only the rest is placed and pressed.
#   bt-gasket run trees/diffusion_policy_fallback.yaml --channel straight   (reads policy/)
version: 1
include: [common.yaml]
root:
  sequence:
    name: Diffusion Policy, Binary+ fallback
    children:
      - home: {}
      - selector:
          name: policy or fallback
          children:
            - sequence:
                name: the policy
                children:
                  - diffusion_policy: {policy: policy, max_time: 300, stall_time: 30}
                  - finish: {}
            - sequence:
                name: Binary+ from what is seated
                children:
                  - look_all: {}
                  - selector:
                      name: plan for the channel
                      children:
                        - sequence:
                            name: closed channel
                            children:
                              - channel_is: {closed: true}
                              - plan: {strategy: binary_plus, corner_guard: true}
                        - plan: {strategy: binary_plus}
                  - run_plan: {}
                  - finish: {}
