# Flow curve of the closed shear cell's material (configs/shear-flow-curve.yaml: r = 2 mm,
# h = 1 mm, tau0 50 Pa, eta_inf 4 Pa s, sigma_t 200 Pa) in the periodic rheometer at a
# prescribed normal stress: a barostat moves the cell height until P_zz = scene.normal_stress,
# the normal stress measured inside the closed cell at 10 1/s (about 110 Pa,
# experiments/closed_cell_normal_stress.py). Start: the cube of five FCC cells a side at the
# zero-stress spacing (500 particles); each rate to a shear strain of 4, the stress averaged from
# strain 1.5 (25 intervals of 0.1 strain). docs/rheometer.md, "At a prescribed normal stress".
#   warpdfc run configs/rheometer-pressure.yaml --workers 1
name: rheometer-pressure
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
  cell: [0.0354, 0.0354, 0.0354]   # five FCC cells of sqrt(2) (2r + h) a side at the start
  normal_stress: 110.0             # Pa, compression positive
  steady_strain: 1.5
solver:
  duration: 0.4
  safety: 1.0
  gravity: [0, 0, 0]
output:
  interval: 0.01
  fields: []
sweep:
  zip:                  # strain 4 and 0.1-strain snapshots at every rate
    scene.rate: [2.5, 5, 10, 20]
    solver.duration: [1.6, 0.8, 0.4, 0.2]
    output.interval: [0.04, 0.02, 0.01, 0.005]
