# Printing at 0.5 m/s with a thin strand (extrusion 0.05 m/s: a tenth of the nozzle area; D = 20 mm, 6 mm layer, 60 mm path), the pass and the lift-off.
# expect: runs
name: extreme-print_0.5ms
device: cpu
seed: 1
scene: {kind: print, nozzle_speed: 0.5, extrusion_speed: 0.05, layer_height: 0.006, path_length: 0.06,
  stations: 2}
solver: {viscous: explicit, duration: 0.16}
output:
  interval: 0.02
  fields: [x, v]
