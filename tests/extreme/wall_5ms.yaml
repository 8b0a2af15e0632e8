# A wall moving at 5 m/s into the same pile: its viscous drag exceeds what the mortar carries.
# expect: refused scene.walls[1].velocity
name: extreme-wall_5ms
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
    velocity: [5.0, 0, 0]
solver: {viscous: explicit, duration: 0.0022}
output:
  interval: 0.0002
  fields: [x, v]
