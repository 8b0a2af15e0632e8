# Abrams cone (200/100 mm, 300 mm high) lifted in 3 s as the standard test prescribes
# (ASTM C143: 5 +- 2 s for the lift). About 8000 particles (aggregate 4 mm, mortar 2 mm):
# a GPU case (minutes); on the CPU it takes hours.
#   warpdfc run configs/slump-abrams.yaml --device cuda
name: slump-abrams
seed: 1
material:
  density: 2300
  aggregate_radius: 0.004
  mortar_thickness: 0.002
  sigma_t: 500
  tau0: 200
  eta_inf: 20
scene:
  kind: slump
  cone: abrams
  lift_speed: 0.1       # 324 mm of lift in 3.24 s
  settle_time: 0.2
  spread_time: 2.0
solver:
  duration: 5.5         # >= 0.2 + 3.24 + 2.0
output:
  interval: 0.1
  fields: [x]
sweep:
  grid:
    material.tau0: [100, 400, 1600]
