# Stiff aggregate contact, E_Na = 1e10 Pa: the elastic bound rules the step.
# expect: runs
name: extreme-e_na_1e10
device: cpu
seed: 1
material: {E_Na: 10000000000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.01}
output:
  interval: 0.005
  fields: [x, v]
