# The particle-size study of configs/convergence-print-size-gpu.yaml with a sixth, finer size
# (r = 0.354 mm, about 24,000 particles) and three seeds a size (the seed jitters where the
# nozzle inserts each particle), so that the seed scatter can be set beside the remaining size
# error (issue #20 item 2). Error-bar companions off: the study is the size error itself.
#   warpdfc run configs/convergence-print-size-seeds-gpu.yaml --device cuda --executor batch
#   python experiments/print_size_seeds.py results/convergence-print-size-seeds-gpu
name: convergence-print-size-seeds-gpu
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 300
  eta_inf: 5
scene:
  kind: print
  nozzle_diameter: 0.016
  nozzle_speed: 0.1
  extrusion_speed: 0.1
  layer_height: 0.008
  layers: 1
  path_length: 0.08
  stations: 4
solver:
  duration: 0.8
  viscous: implicit
error:
  estimates: []
output:
  interval: 0.04
  fields: [x]
sweep:
  zip:
    material.aggregate_radius: [0.002, 0.0014142, 0.001, 0.00070711, 0.0005, 0.00035355]
    material.mortar_thickness: [0.0013333, 0.0009428, 0.0006667, 0.0004714, 0.0003333, 0.0002357]
  grid:
    seed: [1, 2, 3]
