# E_Na = 1e11 Pa with the smallest aggregates (r = 0.5 mm): the smallest auto step of the matrix.
# expect: runs
name: extreme-e_na_1e11_r0.5mm
device: cpu
seed: 1
material: {E_Na: 100000000000.0, aggregate_radius: 0.0005, mortar_thickness: 0.000375}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.002}
output:
  interval: 0.001
  fields: [x, v]
