# 27 particles starting with aggregates interpenetrating by 5 % of r.
# expect: runs
name: extreme-overlap_aggregate_slight
device: cpu
seed: 1
scene: {kind: particles, file: overlap_aggregate_slight.npz}
solver: {viscous: explicit, duration: 0.01}
output:
  interval: 0.005
  fields: [x, v]
