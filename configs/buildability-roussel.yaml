# Layers at failure of a printed wall without build-up, over the contact yield stress, against
# Roussel's n_max = sqrt(3) tau0 / (rho g t) (the wall fails with the first layer count above it).
# The wall of configs/buildability-map.yaml (block deposition, 8 mm layers, 90 particles a layer),
# 12 layers every 0.3 s. CPU: 6 cases, 1.1e6 steps each, about 15 minutes on one core.
#   warpdfc run configs/buildability-roussel.yaml
name: buildability-roussel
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
  layers: 12
  path_length: 0.04
  stations: 2
solver:
  viscous: implicit
  duration: 3.6
output:
  interval: 0.05
  fields: [x]
sweep:
  grid: {material.tau0: [200, 313, 450, 600, 800, 1000]}
