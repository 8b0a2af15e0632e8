# Does the rheometer's answer depend on its cell? The cell of configs/rheometer.yaml (4 cm cube,
# 500 particles) against the cell doubled along each axis (8 cm, 4000 particles), two seeds each
# (the seed jitters the start lattice). Table in docs/rheometer.md. CPU: about 1 min a small case
# and 10 min a large one on one core.
name: rheometer-cell-size
device: auto
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.0015
  E_Nm: 5.0e4
  E_Na: 1.0e8
  sigma_t: 200
  tau0: 50
  eta_inf: 4
scene:
  kind: rheometer
  rate: 10.0
  cell: [0.04, 0.04, 0.04]
  steady_strain: 1.0
solver:
  duration: 0.3
  gravity: [0, 0, 0]
output:
  interval: 0.01
  fields: []
sweep:
  grid:
    scene.cell: [[0.04, 0.04, 0.04], [0.08, 0.08, 0.08]]
    seed: [1, 2]
