# Homogeneous simple shear of a periodic cell (scene rheometer, docs/rheometer.md), CPU-sized:
# a 4 cm cube of the base material (r = 2 mm, h = 1.5 mm), 500 particles, at 10 1/s to a shear
# strain of 3, the stress averaged over strain 1-3.
name: rheometer
device: auto
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.0015
  E_Nm: 5.0e4
  E_Na: 1.0e8
  sigma_t: 200
  tau0: 50
  eta_inf: 4
scene:
  kind: rheometer
  rate: 10.0
  cell: [0.04, 0.04, 0.04]
  steady_strain: 1.0
solver:
  duration: 0.3
  gravity: [0, 0, 0]
output:
  interval: 0.01
  fields: []
