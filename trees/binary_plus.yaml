# Binary+ insertion (the paper's section "3 Insertion Algorithms") with perceive-act-verify
# at every step, local and global recovery; on a closed channel (the trapezoid, any polygon) the
# corner-aware plan of closed_corners.yaml: both flanks of each corner seated before the corner.
# bt-gasket run trees/binary_plus.yaml --channel straight|curved|trapezoid|FILE --seed N
version: 1
include: [common.yaml, closed_corners.yaml]
root:
  sequence:
    name: Binary+
    children:
      - look_all: {}
      - selector:
          name: plan for the channel
          children:
            - sequence:
                name: closed channel
                children:
                  - channel_is: {closed: true}
                  - plan: {strategy: corners}
                  - run_corners: {}
            - sequence:
                name: open channel
                children:
                  - plan: {strategy: binary_plus}
                  - run_plan: {}
      - finish: {}
