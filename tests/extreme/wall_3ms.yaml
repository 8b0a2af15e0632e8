# A wall moving at 3 m/s into the same pile (pushes it 11 mm).
# expect: runs
name: extreme-wall_3ms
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
    velocity: [3.0, 0, 0]
solver: {viscous: explicit, duration: 0.0036667}
output:
  interval: 0.00036667
  fields: [x, v]
