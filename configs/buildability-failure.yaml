# A printed wall to failure, for its picture and its failure mode (docs/buildability.md, "How a
# wall fails"): the wall of configs/buildability-roussel.yaml (block deposition, 8 mm layers of a
# 40 mm piece of a 16 mm nozzle's strand, 90 particles a layer, every 0.3 s, no build-up) at two
# contact yield stresses, 8 layers, positions stored. CPU: 2 cases, about a minute each.
#   warpdfc run configs/buildability-failure.yaml
#   warpdfc draw results/buildability-failure/cases/<id>.nc --out wall.png
name: buildability-failure
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 600
  eta_inf: 5
  kappa0: 1.0e5
scene:
  kind: print
  deposition: block
  cycle_time: 0.3
  nozzle_diameter: 0.016
  nozzle_speed: 0.1
  extrusion_speed: 0.1
  layer_height: 0.008
  layers: 8
  path_length: 0.04
  stations: 2
solver:
  viscous: implicit
  duration: 2.4
output:
  interval: 0.05
  fields: [x]
sweep:
  grid: {material.tau0: [313, 600]}
