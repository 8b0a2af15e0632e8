# A wall at 1 m/s into the pile in a very viscous mortar (eta_inf = 1e3 Pa s, explicit): dt 1.5e-8 s.
# expect: refused solver.dt
name: extreme-wall_1ms_eta_1e3
device: cpu
seed: 1
material: {eta_inf: 1000.0}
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
