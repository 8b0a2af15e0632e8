# The checks behind docs/buildability.md, as explicit cases of the map's wall
# (configs/buildability-map.yaml: 16 mm nozzle at U = V, 8 mm layers, a 40 mm piece, block
# deposition, kappa0 1e5 with implicit viscous stresses):
# - one layer at rest for 0.5 s at 0.1-3 x Roussel's yield stress rho g t / sqrt(3) (104.2 Pa for
#   8 mm), and a 12 mm layer of a 20 mm nozzle's strand (156.3 Pa);
# - the creep of a holding layer (3 x Roussel) over kappa0 = 100 (the default; explicit) to 1e5;
# - a wall that should stand (tau0 2000 Pa, n_max 19): ten layers every 0.3 s, kappa0 1e4 and 1e5.
# CPU: 22 cases, about 4 minutes on one core.
#   warpdfc run configs/buildability-checks.yaml
name: buildability-checks
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 300
  eta_inf: 5
  kappa0: 1.0e5
scene:
  kind: print
  deposition: block
  cycle_time: 0.5
  nozzle_diameter: 0.016
  nozzle_speed: 0.1
  extrusion_speed: 0.1
  layer_height: 0.008
  layers: 1
  path_length: 0.04
  stations: 2
solver:
  viscous: implicit
  duration: 0.5
output:
  interval: 0.02
  fields: [x]
sweep:
  cases:
    - {material.tau0: 10.42}
    - {material.tau0: 31.26}
    - {material.tau0: 52.11}
    - {material.tau0: 72.95}
    - {material.tau0: 104.21}
    - {material.tau0: 156.32}
    - {material.tau0: 208.43}
    - {material.tau0: 312.64}
    - {material.tau0: 15.63, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 46.9, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 78.16, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 109.42, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 156.32, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 234.48, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 312.64, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 468.96, scene.layer_height: 0.012, scene.nozzle_diameter: 0.02, scene.path_length: 0.045}
    - {material.tau0: 312.8, material.kappa0: 100, solver.viscous: explicit}
    - {material.tau0: 312.8, material.kappa0: 1000.0}
    - {material.tau0: 312.8, material.kappa0: 10000.0}
    - {material.tau0: 312.8, material.kappa0: 100000.0}
    - {material.tau0: 2000, material.kappa0: 10000.0, scene.layers: 10, scene.cycle_time: 0.3, solver.duration: 3.0, output.interval: 0.05}
    - {material.tau0: 2000, material.kappa0: 100000.0, scene.layers: 10, scene.cycle_time: 0.3, solver.duration: 3.0, output.interval: 0.05}
