# Most viscous mortar of the range, eta_inf = 1e4 Pa s, explicit, settling for 1 s: dt would be 1.5e-9 s.
# expect: refused solver.duration
name: extreme-eta_1e4_explicit
device: cpu
seed: 1
material: {eta_inf: 10000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 1.0}
output:
  interval: 0.1
  fields: [x, v]
