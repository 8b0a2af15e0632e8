# Aggregates starting 5 % of r into each other with the stiffest aggregate contact, E_Na = 1e11 Pa.
# expect: refused scene.file
name: extreme-overlap_slight_e_na_1e11
device: cpu
seed: 1
material: {E_Na: 100000000000.0}
scene: {kind: particles, file: overlap_aggregate_slight.npz}
solver: {viscous: explicit, duration: 0.002}
output:
  interval: 0.0005
  fields: [x, v]
