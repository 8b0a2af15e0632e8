# Shear-thickening mortar (n = 2) pushed by a wall at 0.1 m/s (5.5 mm).
# expect: runs
name: extreme-n_2_wall_0.1ms
device: cpu
seed: 1
material: {n: 2.0}
scene:
  kind: particles
  file: pile.npz
  walls:
  - type: plane
    point: [0, 0, 0]
    normal: [0, 0, 1]
    padding: 0.0015
  - type: plane
    point: [-0.0045, 0, 0]
    normal: [1, 0, 0]
    padding: 0.0015
    velocity: [0.1, 0, 0]
solver: {viscous: explicit, duration: 0.055}
output:
  interval: 0.0055
  fields: [x, v]
