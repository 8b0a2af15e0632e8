# Roussel's single-layer criterion with a calibrated material (issue #19 item 5): one 8 mm
# layer at rest for 0.5 s (configs/buildability-checks.yaml's, at the default kappa0), its
# material given as the *macroscopic* Bingham rheology a lab measures, 0.7 and 1.4 times
# rho g t / sqrt(3) = 104.2 Pa. The runner calibrates the contact tau0 and eta_inf of each in
# the periodic rheometer (docs/calibration.md) before the layers run; sweep.nc records the
# contact values (contact_tau0, contact_eta_inf). The layer should fail at 0.7 and stand at 1.4.
#   warpdfc run configs/roussel-calibrated.yaml --device cuda
name: roussel-calibrated
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  sigma_t: 2500
rheology:
  tau0: 104.2
  eta_pl: 5
  rates: [5, 10, 20]
  rheometer: {cell: [0.03, 0.03, 0.03]}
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
  duration: 0.5
output:
  interval: 0.02
  fields: [x]
sweep:
  cases:
    - {rheology.tau0: 72.94}
    - {rheology.tau0: 145.9}
