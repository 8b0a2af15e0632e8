# eta_inf = 1e3 Pa s with explicit viscous stresses: the viscous bound rules (dt 1.5e-8 s).
# expect: runs
name: extreme-eta_1e3
device: cpu
seed: 1
material: {eta_inf: 1000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.002}
output:
  interval: 0.001
  fields: [x, v]
