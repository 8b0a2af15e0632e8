# Flow curve of the closed shear cell's material (configs/shear-flow-curve.yaml: r = 2 mm,
# h = 1 mm, tau0 50 Pa, eta_inf 4 Pa s, sigma_t 200 Pa) in the periodic rheometer: a cube of five
# FCC cells a side at the zero-stress spacing (500 particles, the closed cell's packing), each
# rate to a shear strain of 3, the stress averaged from strain 1. docs/rheometer.md compares it
# with the closed cell. About 3 minutes on one CPU core.
name: rheometer-flow-curve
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
  cell: [0.0354, 0.0354, 0.0354]   # five FCC cells of sqrt(2) (2r + h) a side
  steady_strain: 1.0
solver:
  duration: 0.3
  safety: 1.0
  gravity: [0, 0, 0]
output:
  interval: 0.01
  fields: []
sweep:
  zip:                  # strain 3 and 0.1-strain snapshots at every rate
    scene.rate: [2.5, 5, 10, 20]
    solver.duration: [1.2, 0.6, 0.3, 0.15]
    output.interval: [0.04, 0.02, 0.01, 0.005]
