# The yield bridge (material.yield_bridge, docs/contact-extensions.md) in the map's wall: contact
# tau0 600 Pa, 8 mm layers laid as blocks every 0.2 s, no build-up, 12 layers, over kappa0
# 1e5 / 1e6 / 1e7 and two time steps (solver.safety 0.5 and 0.25: dt auto and half of it).
# Without the bridge the same wall failed at layer 6 / 9 / 13 over those kappa0
# (docs/buildability.md, "The regularisation"); with it, issue 20 item 3 asks for at most one
# layer between them and between the two steps. G = 2e5 Pa: a yield strain tau0 / G of 0.3 %.
# CPU: 6 cases, 0.75-1.5e6 steps each (docs/buildability.md, "Yield without creep", has the
# measured times).
#   warpdfc run configs/buildability-yield-bridge.yaml --workers 1
#   (layers_at_failure, failure_time in results/buildability-yield-bridge/sweep.nc)
name: buildability-yield-bridge
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 600
  eta_inf: 5
  kappa0: 1.0e5
  A_thix: 0
  rest_strain: 0.02
  yield_bridge: {G: 2.0e5}
scene:
  kind: print
  deposition: block
  cycle_time: 0.2
  nozzle_diameter: 0.016
  nozzle_speed: 0.1
  extrusion_speed: 0.1
  layer_height: 0.008
  layers: 12
  path_length: 0.04
  stations: 2
solver:
  viscous: implicit
  duration: 2.4
output:
  interval: 0.05
  fields: [x]
sweep:
  grid: {material.kappa0: [1.0e5, 1.0e6, 1.0e7], solver.safety: [0.5, 0.25]}
