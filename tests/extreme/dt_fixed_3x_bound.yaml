# A fixed step three times the stable bound.
# expect: refused solver.dt
name: extreme-dt_fixed_3x_bound
device: cpu
seed: 1
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02, dt: 4.4e-06}
output:
  interval: 0.005
  fields: [x, v]
