# Uniform size distribution, r = 1-3 mm (h = 1.5 mm), 60 particles settling in a box.
# expect: runs
name: extreme-uniform
device: cpu
seed: 1
material:
  aggregate_radius: {distribution: uniform, min: 0.001, max: 0.003}
scene:
  kind: particles
  file: uniform.npz
  walls:
  - type: box
    lo: [0, 0, 0]
    hi: [0.036, 0.036, 0.05]
    open_top: true
    padding: 0.0015
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
