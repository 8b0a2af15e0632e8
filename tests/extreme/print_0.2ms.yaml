# Printing at 0.2 m/s (D = 20 mm, 6 mm layer, 50 mm path), the whole pass and the lift-off.
# expect: runs
name: extreme-print_0.2ms
device: cpu
seed: 1
scene: {kind: print, nozzle_speed: 0.2, extrusion_speed: 0.05, layer_height: 0.006, path_length: 0.05,
  stations: 1}
solver: {viscous: explicit, duration: 0.36}
output:
  interval: 0.04
  fields: [x, v]
