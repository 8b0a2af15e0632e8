# Size ratio 1:10: one 5 mm aggregate and 80 of 0.5 mm (h = 0.5 mm) settling in a box.
# expect: runs
name: extreme-ratio10
device: cpu
seed: 1
material:
  aggregate_radius: {distribution: uniform, min: 0.0005, max: 0.005}
  mortar_thickness: 0.0005
scene:
  kind: particles
  file: ratio10.npz
  walls:
  - type: box
    lo: [0, 0, 0]
    hi: [0.024, 0.024, 0.04]
    open_top: true
    padding: 0.0005
solver: {viscous: explicit, duration: 0.01}
output:
  interval: 0.005
  fields: [x, v]
