# A piston moving down at 2 m/s into 64 particles in a box (2 mm of travel into the packing).
# expect: runs
name: extreme-piston_2ms
device: cpu
seed: 1
scene:
  kind: particles
  file: boxed.npz
  walls:
  - type: box
    lo: [0, 0, 0]
    hi: [0.0255, 0.0255, 0.05]
    open_top: true
    padding: 0.0015
  - type: plane
    point: [0, 0, 0.0245]
    normal: [0, 0, -1]
    padding: 0.0015
    velocity: [0, 0, -2.0]
solver: {viscous: explicit, duration: 0.001}
output:
  interval: 0.0002
  fields: [x, v]
