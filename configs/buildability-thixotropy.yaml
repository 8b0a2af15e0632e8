# The wall of configs/buildability-map.yaml (contact tau0 600 Pa, 8 mm layers every 0.3 s, 10
# layers) with the DFC authors' structural parameter instead of A_thix: at rest lambda = t / T
# (m = 0), so the yield stress grows as tau0 (1 + t / T), Roussel's linear build-up with
# A = tau0 / T = 200, 400, 800 Pa/s (n_max 13.6, inf, inf; without build-up 5.8); flow breaks the
# structure down as exp(-beta_f * strain), not at the first instant a contact's rate exceeds its
# regularisation rate (the A_thix reset rule). CPU: 3 cases, about 8 minutes on one core.
#   warpdfc run configs/buildability-thixotropy.yaml
#   python experiments/buildability_map.py results/buildability-thixotropy   # the table
name: buildability-thixotropy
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
  layers: 10
  path_length: 0.04
  stations: 2
solver:
  viscous: implicit
  duration: 3.0
output:
  interval: 0.05
  fields: [x]
sweep:
  cases:
    - {material.thixotropy: {T: 3.0, beta_f: 10.0}}
    - {material.thixotropy: {T: 1.5, beta_f: 10.0}}
    - {material.thixotropy: {T: 0.75, beta_f: 10.0}}
