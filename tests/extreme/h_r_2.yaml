# Thickest mortar layer of the range, h/r = 2 (h = 4 mm on r = 2 mm).
# expect: runs
name: extreme-h_r_2
device: cpu
seed: 1
material: {mortar_thickness: 0.004}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
