# 27 particles starting with their mortar squeezed to 97.5 % (neighbours at 2 r + 0.025 h), no walls.
# expect: runs
name: extreme-overlap_mortar
device: cpu
seed: 1
scene: {kind: particles, file: overlap_mortar.npz}
solver: {viscous: explicit, duration: 0.01}
output:
  interval: 0.005
  fields: [x, v]
