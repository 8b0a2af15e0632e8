# Strongly shear-thinning mortar, n = 0.2 (tau0 = 100 Pa).
# expect: runs
name: extreme-n_0.2
device: cpu
seed: 1
material: {n: 0.2}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
