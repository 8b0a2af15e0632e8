# A wall moving at 1 m/s into a 60-particle pile on a floor (pushes it 11 mm).
# expect: runs
name: extreme-wall_1ms
device: cpu
seed: 1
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
    velocity: [1.0, 0, 0]
solver: {viscous: explicit, duration: 0.011}
output:
  interval: 0.001
  fields: [x, v]
