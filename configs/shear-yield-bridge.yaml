# Flow curve of the buildability wall's mortar (configs/buildability-yield-bridge.yaml: contact
# tau0 600 Pa, eta_inf 5 Pa s, r 1.5 mm, h 1 mm, E_Nm 5e5 Pa, kappa0 1e5, implicit viscous
# stresses) in the plane-shear cell, with the yield bridge: three rates, each to a shear strain
# of 3 (stress averaged from strain 1). Its Bingham fit is the macroscopic yield stress that
# Roussel's n_max takes (docs/buildability.md, "Yield without creep"); the same without the
# bridge: --set material.yield_bridge=null.
#   warpdfc run configs/shear-yield-bridge.yaml --workers 1
#   python experiments/flow_curve.py results/shear-yield-bridge
name: shear-yield-bridge
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 600
  eta_inf: 5
  kappa0: 1.0e5
  yield_bridge: {G: 2.0e5}
scene:
  kind: shear
  gap: 0.015
  length: 0.06
  width: 0.028
  steady_strain: 1.0
  central_fraction: 0.33
solver:
  viscous: implicit
  duration: 0.6
  gravity: [0, 0, 0]
output:
  interval: 0.02
  fields: []
sweep:
  zip:
    scene.shear_rate: [5, 10, 20]
    solver.duration: [0.6, 0.3, 0.15]
    output.interval: [0.02, 0.01, 0.005]
