# The same for 20 s of simulated time: hundreds of millions of steps.
# expect: refused solver.duration
name: extreme-e_na_1e11_long
device: cpu
seed: 1
material: {E_Na: 100000000000.0, aggregate_radius: 0.0005, mortar_thickness: 0.000375}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 20.0}
output:
  interval: 1.0
  fields: [x, v]
