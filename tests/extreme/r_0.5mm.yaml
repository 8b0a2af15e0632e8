# Smallest aggregates of the range, r = 0.5 mm (h = 0.375 mm).
# expect: runs
name: extreme-r_0.5mm
device: cpu
seed: 1
material: {aggregate_radius: 0.0005, mortar_thickness: 0.000375}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.01}
output:
  interval: 0.005
  fields: [x, v]
