# Least viscous mortar of the range, eta_inf = 0.1 Pa s: barely damped.
# expect: runs
name: extreme-eta_0.1
device: cpu
seed: 1
material: {eta_inf: 0.1}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
