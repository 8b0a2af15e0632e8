# A hollow cylinder printed from G-code: configs/gcode/hollow-cylinder.gcode (radius 0.25 m,
# 3 layers of 10 mm, each layer two half-turn arcs by I/J at F3000 = 50 mm/s; written by
# experiments/make_gcode.py). The nozzle follows the arcs (retargeted often enough that it stays
# within 1 % of its padding of the circle); no E values, so the arcs extrude at the pump's rate.
# GPU-sized: 95 s of printing (4.7e7 steps at the contact's bound) and about 2.6e4 particles;
# on a CPU check it with `warpdfc run configs/print-hollow-cylinder.yaml --dry-run`.
#   warpdfc run configs/print-hollow-cylinder.yaml --device cuda
name: print-hollow-cylinder
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5
  tau0: 300             # >= rho g t / sqrt(3) = 130 Pa (Roussel) for t = 10 mm
  eta_inf: 5
scene:
  kind: print
  nozzle_diameter: 0.016
  nozzle_speed: 0.05    # moves before the file's first F (none here: F3000 comes first)
  extrusion_speed: 0.1  # 10 mm layers: at most D sqrt(U / V) = 22.6 mm at 50 mm/s
  stations: 8
  gcode: gcode/hollow-cylinder.gcode   # relative to this file's folder
solver:
  duration: 94.7        # >= the time from the first extrusion to the last
output:
  interval: 0.5
  fields: [x]
