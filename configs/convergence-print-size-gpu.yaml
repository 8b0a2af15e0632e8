# The particle-size study of configs/convergence-print-size.yaml carried to finer sizes, for a
# GPU: aggregate radius 2 mm to 0.5 mm in steps of sqrt(2) (mortar thickness 2/3 of it), 137 to
# 8520 particles (137, 377, 1054, 3021, 8520). The mortar's viscous stresses are implicit
# (solver.viscous: implicit) so that the step follows the elastic bound, which falls as r, not
# the viscous one, which falls as r^2: 1.9e5 to 7.6e5 steps a case (2.1e6 in all) instead of
# 2.3e5 to 3.6e6 (explicit). On the CPU study's sizes the two treatments' widths differ by up
# to 5 % (r = 1.5 mm), within the scatter of the width there (docs/stability.md).
#   warpdfc run configs/convergence-print-size-gpu.yaml --device cuda --workers 5
#   python experiments/work_precision.py results/convergence-print-size-gpu
# Run with a sixth size and three seeds as configs/convergence-print-size-seeds-gpu.yaml
# (docs/stability.md, "Particle size": 138 s for its 18 cases on an H200).
name: convergence-print-size-gpu
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 300
  eta_inf: 5
scene:
  kind: print
  nozzle_diameter: 0.016
  nozzle_speed: 0.1
  extrusion_speed: 0.1
  layer_height: 0.008
  layers: 1
  path_length: 0.08
  stations: 4
solver:
  duration: 0.8
  viscous: implicit
output:
  interval: 0.04
  fields: [x]
sweep:
  zip:
    material.aggregate_radius: [0.002, 0.0014142, 0.001, 0.00070711, 0.0005]
    material.mortar_thickness: [0.0013333, 0.0009428, 0.0006667, 0.0004714, 0.0003333]
