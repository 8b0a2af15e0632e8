# E_Na = 1e11 Pa, eta_inf = 1e4 Pa s (implicit), r = 0.5 mm: everything stiff at once.
# expect: runs
name: extreme-stiff_viscous_small
device: cpu
seed: 1
material: {E_Na: 100000000000.0, eta_inf: 10000.0, aggregate_radius: 0.0005, mortar_thickness: 0.000375}
scene: {kind: bed, particles: 64}
solver: {duration: 0.002, viscous: implicit}
output:
  interval: 0.001
  fields: [x, v]
