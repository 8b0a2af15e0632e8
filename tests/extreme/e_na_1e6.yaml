# Softest aggregate modulus of the range, E_Na = 1e6 Pa (20 x the mortar's).
# expect: runs
name: extreme-e_na_1e6
device: cpu
seed: 1
material: {E_Na: 1000000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
