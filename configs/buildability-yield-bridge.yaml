# The yield bridge (material.yield_bridge, docs/contact-extensions.md) in the map's wall
# (configs/buildability-map.yaml: contact tau0 600 Pa, 8 mm layers laid as blocks, 10 layers,
# kappa0 1e5 implicit, rest_strain 0.02), G = 2e5 Pa (a yield strain tau0 / G of 0.3 %): without
# build-up at two time steps (solver.safety 0.5, dt auto, and 0.25, half of it), and with
# A_thix 200 Pa/s at t_c 0.2 and 0.45 s. Without the bridge the wall failed at layer 6 / 9 / 13 at
# kappa0 1e5 / 1e6 / 1e7 (t_c 0.2 s, docs/buildability.md, "The regularisation"); with it the law
# has no kappa0 for n = 1 (tests/test_yield_bridge.py). The default error block adds a dt
# companion to every case.
# CPU: 4 cases, 0.7-1.5e6 steps each, 12-23 minutes a case with its companion on a host loaded
# 5-7 times over (docs/buildability.md, "Yield without creep", has the measured table).
#   warpdfc run configs/buildability-yield-bridge.yaml --workers 2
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
  layers: 10
  path_length: 0.04
  stations: 2
solver:
  viscous: implicit
  duration: 2.0
output:
  interval: 0.05
  fields: [x]
sweep:
  cases:
    - {solver.safety: 0.5}
    - {solver.safety: 0.25}
    - {material.A_thix: 200}
    - {material.A_thix: 200, scene.cycle_time: 0.45, solver.duration: 4.5}
