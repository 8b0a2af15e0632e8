# Mortar stiffer than the aggregate contact: E_Nm = 1e7 Pa, E_Na = 1e6 Pa (the viscous bound rules).
# expect: runs
name: extreme-e_nm_1e7_e_na_1e6
device: cpu
seed: 1
material: {E_Nm: 10000000.0, E_Na: 1000000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
