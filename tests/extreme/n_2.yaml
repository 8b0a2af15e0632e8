# Strongly shear-thickening mortar, n = 2.
# expect: runs
name: extreme-n_2
device: cpu
seed: 1
material: {n: 2.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
