# A square wall printed from G-code: configs/gcode/square-wall.gcode (a 0.3 m square centred on
# the origin, four corners, 3 layers of 10 mm at F3000 = 50 mm/s; written by
# experiments/make_gcode.py). Layers follow from Z; no E values, so every G1 extrudes at the
# pump's rate (extrusion_speed) and the G0 rises extrude nothing.
# GPU-sized: 72 s of printing (3.6e7 steps at the contact's bound) and about 2e4 particles;
# on a CPU check it with `warpdfc run configs/print-square-wall.yaml --dry-run`.
#   warpdfc run configs/print-square-wall.yaml --device cuda
name: print-square-wall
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
  gcode: gcode/square-wall.gcode   # relative to this file's folder
solver:
  duration: 72.4        # >= the time from the first extrusion to the last
output:
  interval: 0.5
  fields: [x]
