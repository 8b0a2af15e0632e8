# eta_inf = 1e4 Pa s with implicit viscous stresses: the elastic step.
# expect: runs
name: extreme-eta_1e4_implicit
device: cpu
seed: 1
material: {eta_inf: 10000.0}
scene: {kind: bed, particles: 64}
solver: {duration: 0.02, viscous: implicit}
output:
  interval: 0.005
  fields: [x, v]
