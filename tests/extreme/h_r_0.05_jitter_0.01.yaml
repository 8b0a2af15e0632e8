# Thinnest mortar, h/r = 0.05, on a lattice jittered by 1 % of the spacing.
# expect: runs
name: extreme-h_r_0.05_jitter_0.01
device: cpu
seed: 1
material: {mortar_thickness: 0.0001}
scene: {kind: bed, particles: 64, jitter: 0.01}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
