# warpdfc calibrate TARGET (docs/calibration.md): the contact tau0 and eta_inf whose rheometer
# flow curve is a printable Bingham mortar of yield stress 200 Pa and plastic viscosity 10 Pa s
# at 10 and 20 1/s, with the particles of configs/rheometer.yaml (r = 2 mm, h = 1.5 mm) in its
# converged 4 cm periodic cell (500 particles), each run to a shear strain of 2.5 averaged over
# strain 1-2.5 in intervals of 0.1 strain (CPU-sized: the lower rates cost 1 / rate).
particles:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.0015
  E_Nm: 5.0e4
  E_Na: 1.0e8
  sigma_t: 200
target: {model: bingham, tau0: 200, eta_pl: 10}
rates: [10, 20]
rheometer:
  cell: [0.04, 0.04, 0.04]
  steady_strain: 1.0
calibration:
  strain: 2.5
  samples: 25
