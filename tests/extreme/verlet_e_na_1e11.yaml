# Velocity Verlet with E_Na = 1e11 Pa.
# expect: runs
name: extreme-verlet_e_na_1e11
device: cpu
seed: 1
material: {E_Na: 100000000000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.005, integrator: velocity_verlet}
output:
  interval: 0.005
  fields: [x, v]
