# Thinnest mortar layer of the range, h/r = 0.05 (h = 0.1 mm on r = 2 mm), on the default lattice jitter (5 % of the spacing).
# expect: refused scene.jitter
name: extreme-h_r_0.05
device: cpu
seed: 1
material: {mortar_thickness: 0.0001}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
