# Shear-thickening mortar (n = 2) hit by a wall at 5 m/s: at the rate it drives (about 1e3 1/s) the viscosity is ten times eta0, and the explicit step it needs is below the float32 floor of 5 m/s (and the drive would crush the skeleton: scene.walls[1].velocity is refused next).
# expect: refused solver.dt
name: extreme-n_2_wall_5ms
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
    velocity: [5.0, 0, 0]
solver: {viscous: explicit, duration: 0.0022}
output:
  interval: 0.0002
  fields: [x, v]
