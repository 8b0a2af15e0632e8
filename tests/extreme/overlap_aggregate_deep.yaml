# 27 particles starting with aggregates interpenetrating by 40 % of r.
# expect: refused scene.file
name: extreme-overlap_aggregate_deep
device: cpu
seed: 1
scene: {kind: particles, file: overlap_aggregate_deep.npz}
solver: {viscous: explicit, duration: 0.01}
output:
  interval: 0.005
  fields: [x, v]
