# Reference: 64 particles settling in a padded box, default mortar (r = 2 mm, h = 1.5 mm).
# expect: runs
name: extreme-bed_base
device: cpu
seed: 1
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
