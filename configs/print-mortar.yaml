# The scene's default geometry (20 mm nozzle, 12 mm layer, 50 mm/s, 150 mm pass) with the
# material's default particles (aggregate 2 mm, mortar 1.5 mm) and a printable mortar: the
# yield stress is raised from the material default 100 Pa, which is below Roussel's
# rho g t / sqrt(3) = 156 Pa for a 12 mm layer, to 400 Pa. 306 particles, 4.4e6 steps at the
# viscous bound of eta_inf = 20 Pa s: about 7 minutes on one CPU core.
name: print-mortar
seed: 1
material:
  E_Nm: 5.0e5
  tau0: 400
  eta_inf: 20
scene:
  kind: print
solver:
  duration: 3.2         # print time 0.15 m / 0.05 m/s = 3 s, then 0.2 s at rest
output:
  interval: 0.1
  fields: [x]
