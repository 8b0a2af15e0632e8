# Convergence in particle size of a printed strand (the quickstart's squeezed strand, 16 mm
# nozzle 8 mm above a rough bed): aggregate radius and mortar thickness shrink together (h/r =
# 2/3), so the number of particles across the strand grows. r = 2 mm is the coarsest the nozzle
# takes (3 effective diameters across). About 5 minutes on one CPU core (the 1 mm case: 3 min).
#   warpdfc run configs/convergence-print-size.yaml
#   python experiments/work_precision.py results/convergence-print-size
#
# Per case, sweep.nc holds `mass_residual`, the mass-conservation residual (analytic: deposited
# volume = flux x time), and, being a particle-size study of the print scene, `error_vs_finest` (the
# strand width against the finest case's, relative) and `observed_order` (warpdfc.convergence),
# next to `wall_time`; work_precision.py draws both errors against wall time, one marker a size.
#
# Measured 2026-12-13 (CPU, one core; docs/stability.md, "Particle size"): widths 29.3, 24.4,
# 22.6, 26.1, 26.4 mm at r = 2, 1.75, 1.5, 1.25, 1 mm (137 to 1054 particles), mass residual
# 1.6-7.1 %: the strand is 2-3 particles high and its width is not converged (it moves by 7-17 %
# between neighbouring sizes, in both directions, so no order can be observed). The finer sizes
# are configs/convergence-print-size-gpu.yaml.
name: convergence-print-size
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
output:
  interval: 0.04
  fields: [x]
sweep:
  zip:
    material.aggregate_radius: [0.002, 0.00175, 0.0015, 0.00125, 0.001]
    material.mortar_thickness: [0.0013333, 0.0011667, 0.001, 0.0008333, 0.0006667]
