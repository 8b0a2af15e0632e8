# One strand, squeezed: a 16 mm nozzle 8 mm above a rough bed (half the free strand diameter
# D sqrt(U/V) = 16 mm), mortar particles of 4 mm zero-stress diameter; the case of
# tests/test_print.py. CPU-sized: 266 particles, about 30 s on one core.
#   warpdfc run configs/print-strand.yaml
#   python experiments/print_cross_section.py results/print-strand/cases/<id>.nc
name: print-strand
seed: 1
material:
  density: 2300
  aggregate_radius: 0.0015
  mortar_thickness: 0.001
  E_Nm: 5.0e5           # stiff: the column in the nozzle hardly compresses under the extrusion pressure
  tau0: 300             # >= rho g t / sqrt(3) = 104 Pa (Roussel) for t = 8 mm
  eta_inf: 5            # low plastic viscosity: a longer stable step (viscous bound)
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
  duration: 0.8         # >= the print time path_length / nozzle_speed
output:
  interval: 0.04
  fields: [x]
