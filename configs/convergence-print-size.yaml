# Convergence in particle size of a printed strand (the quickstart's squeezed strand, 16 mm
# nozzle 8 mm above a rough bed): aggregate radius and mortar thickness shrink together (h/r
# fixed), so the number of particles across the strand grows. Each case's `error` is the
# strand's mass-conservation residual (analytic: deposited volume = flux x time), next to its
# wall_time; compare the metrics (strand_width, area_ratio) across sizes in the summary table:
#   warpdfc run configs/convergence-print-size.yaml
# experiments/work_precision.py draws time-step studies only; it does not yet read a size sweep.
# Measured 2026-12-13 on one CPU core: r = 2 mm: width 30.6 mm, area ratio 0.99, error 0.8 %,
# 5 s; r = 1.5 mm: width 22.6 mm, area ratio 0.92, error 1.6 %, 25 s (the stadium estimate is
# 26.9 mm). With 2-3 particles across the strand height the width is far from converged; the
# 1 mm size (add it to the zip) needs a GPU (about 20 min on a CPU core).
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
    material.aggregate_radius: [0.002, 0.0015]
    material.mortar_thickness: [0.00133, 0.001]
