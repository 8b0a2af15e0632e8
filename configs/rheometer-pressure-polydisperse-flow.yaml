# The flow curve of configs/rheometer-pressure.yaml (110 Pa) with the polydisperse aggregates of
# configs/rheometer-pressure-polydisperse.yaml (radius uniform in 1.5-2.5 mm) in its small cell
# (500 particles), where the monodisperse lattice orders into sliding layers. Each rate to a
# strain of 4, averaged from strain 1.5 (the 10 1/s case is the polydisperse config's small cell).
#   warpdfc run configs/rheometer-pressure-polydisperse-flow.yaml --workers 1
name: rheometer-pressure-polydisperse-flow
seed: 1
material:
  density: 2300
  aggregate_radius: {distribution: uniform, min: 0.0015, max: 0.0025}
  mortar_thickness: 0.001
  sigma_t: 200
  tau0: 50
  eta_inf: 4
scene:
  kind: rheometer
  rate: 10.0
  cell: [0.04243, 0.04243, 0.04243]   # five FCC cells of sqrt(2) (2 r_max + h)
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
  zip:
    scene.rate: [2.5, 5, 20]
    solver.duration: [1.6, 0.8, 0.2]
    output.interval: [0.04, 0.02, 0.005]
