# Flow curve of one material in the plane-shear cell (233 particles): four shear rates, each run
# to a shear strain of 3 (stress averaged from strain 1), snapshots every 0.1 of strain. About
# 4 minutes on two CPU cores (--workers 2).
#   warpdfc run configs/shear-flow-curve.yaml
#   python experiments/flow_curve.py results/shear-flow-curve
name: shear-flow-curve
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
  gap: 0.015            # between the centres of the layers the rough plates hold
  length: 0.06
  width: 0.028
  steady_strain: 1.0
  central_fraction: 0.33
solver:
  duration: 1.2
  safety: 1.0
  gravity: [0, 0, 0]    # a rheometer: the weight of a cell a few particles thick is an artefact
output:
  interval: 0.04
  fields: []
sweep:
  zip:                  # strain 3 and 0.1-strain snapshots at every rate
    scene.shear_rate: [2.5, 5, 10, 20]
    solver.duration: [1.2, 0.6, 0.3, 0.15]
    output.interval: [0.04, 0.02, 0.01, 0.005]
