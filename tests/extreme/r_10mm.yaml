# Largest aggregates of the range, r = 10 mm (h = 7.5 mm).
# expect: runs
name: extreme-r_10mm
device: cpu
seed: 1
material: {aggregate_radius: 0.01, mortar_thickness: 0.0075}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.05}
output:
  interval: 0.01
  fields: [x, v]
