# A wall at 3 m/s into the pile with the softest aggregate contact, E_Na = 1e6 Pa.
# expect: refused scene.walls[1].velocity
name: extreme-wall_3ms_e_na_1e6
device: cpu
seed: 1
material: {E_Na: 1000000.0}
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
