# Softest mortar of the range, E_Nm = 1e3 Pa: the bed sinks onto its aggregates.
# expect: runs
name: extreme-e_nm_1e3
device: cpu
seed: 1
material: {E_Nm: 1000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
