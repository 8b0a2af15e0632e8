# Calibration grid: flow curves (three rates) for a 2 x 2 grid of the contact law's yield stress
# and plastic viscosity (12 cases; a GPU study, or about 15 minutes on two CPU cores);
# experiments/flow_curve.py fits each curve and solves for the contact
# values that reproduce a measured Bingham yield stress and plastic viscosity:
#   warpdfc run configs/shear-calibration.yaml
#   python experiments/flow_curve.py results/shear-calibration --target-tau0 80 --target-eta 5
name: shear-calibration
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.001
  sigma_t: 200
  tau0: 50
  eta_inf: 4
scene:
  kind: shear
  gap: 0.015
  length: 0.06
  width: 0.028
  steady_strain: 1.0
  central_fraction: 0.33
solver:
  duration: 0.6
  safety: 1.0
  gravity: [0, 0, 0]
output:
  interval: 0.02
  fields: []
sweep:
  grid:
    material.tau0: [50, 200]
    material.eta_inf: [4, 8]
  zip:
    scene.shear_rate: [5, 10, 20]
    solver.duration: [0.6, 0.3, 0.15]
    output.interval: [0.02, 0.01, 0.005]
