# The 1:10 file with material.aggregate_radius left at 2 mm: the auto step is made for the file's smallest (0.5 mm) particle all the same.
# expect: runs
name: extreme-ratio10_radius_mismatch
device: cpu
seed: 1
material: {mortar_thickness: 0.0005}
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
