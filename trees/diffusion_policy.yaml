# The Diffusion Policy baseline (Chi et al., 2023; the paper's fourth method) as a skill:
# receding-horizon control inside the tree, so it gets the live view, the tick log, the time
# limit, the trials and the table like every other method. Train the policy first:
#   bt-gasket demos trees/binary_plus.yaml -n 250 --channel straight --pose fixed --out demos/
#   bt-gasket train-policy demos/ -o policy/
# then: bt-gasket run trees/diffusion_policy.yaml --channel straight   (the policy/ folder)
version: 1
include: [common.yaml]
root:
  sequence:
    name: Diffusion Policy
    children:
      - home: {}
      - diffusion_policy: {policy: policy, max_time: 540}
      # the policy writes no /channel: look at the whole scene so finish can judge it
      - look_all: {}
      - finish: {}
