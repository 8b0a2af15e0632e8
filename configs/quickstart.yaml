# The README's default job: a small print window on one CPU core in a few minutes.
# One squeezed strand per case (16 mm nozzle over a rough bed, a printable mortar with
# tau0 = 300 Pa >= rho g t / sqrt(3)), nozzle speed x layer height at a fixed flow; the run
# prints a progress line per case and a printability table at the end.
#   warpdfc run configs/quickstart.yaml
#   python experiments/printability_map.py results/quickstart
name: quickstart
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
output:
  interval: 0.04
  fields: [x]
sweep:
  grid:
    scene.nozzle_speed: [0.1, 0.14]
    scene.layer_height: [0.006, 0.008]
