# Abrams cone (200/100 mm, 300 mm high) at CPU size: coarse particles (aggregate 10 mm, mortar
# 5 mm), implicit viscous stresses, a faster lift (0.3 m/s) and a shorter spread. Two cases in
# about 2 minutes on one core. Measured on the development host (2026-12-13): tau0 = 100 Pa
# spread to 526 mm (slump 143 mm) and the Roussel-Coussot formula inferred 97 Pa from the final
# shape (error -3 %, spread regime); tau0 = 1600 Pa slumped 107 mm to a 324 mm pat (not in the
# spread regime: no inferred-stress check).
#   warpdfc run configs/slump-abrams-coarse.yaml
#   python experiments/slump_profile.py results/slump-abrams-coarse/cases/<id>.nc
name: slump-abrams-coarse
seed: 1
material:
  density: 2300
  aggregate_radius: 0.01
  mortar_thickness: 0.005
  sigma_t: 500
  tau0: 200
  eta_inf: 20
scene:
  kind: slump
  cone: abrams
  lift_speed: 0.3
  settle_time: 0.2
  spread_time: 0.8
solver:
  duration: 2.2
  viscous: implicit
output:
  interval: 0.1
  fields: [x]
sweep:
  grid:
    material.tau0: [100, 1600]
