# Does the rheometer's answer at a prescribed normal stress depend on its cell? The start cube of
# configs/rheometer-pressure.yaml (five FCC cells a side, 35.4 mm, 500 particles) against seven
# cells a side (49.5 mm, 1372 particles: 1.4 times each length, 2.7 times the volume; the doubled
# cell, 4000 particles, costs about 25 min a case on one shared CPU core), two seeds each (the seed
# jitters the start lattice), at 10 1/s and 110 Pa to a strain of 4, averaged from strain 1.5.
# Table in docs/rheometer.md.
#   warpdfc run configs/rheometer-pressure-cell-size.yaml --workers 1
name: rheometer-pressure-cell-size
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.001
  sigma_t: 200
  tau0: 50
  eta_inf: 4
scene:
  kind: rheometer
  rate: 10.0
  cell: [0.0354, 0.0354, 0.0354]
  normal_stress: 110.0
  steady_strain: 1.5
solver:
  duration: 0.4
  safety: 1.0
  gravity: [0, 0, 0]
output:
  interval: 0.01
  fields: []
sweep:
  zip:                  # seed 1 of the small cell is the 10 1/s case of configs/rheometer-pressure.yaml
    scene.cell: [[0.0354, 0.0354, 0.0354], [0.0495, 0.0495, 0.0495], [0.0495, 0.0495, 0.0495]]
    seed: [2, 1, 2]
