# Mini-slump (Kantro cone, 38/19 mm, 57 mm high) of coarse particles, four yield stresses.
# CPU-sized: 242 particles (aggregate 2 mm, mortar 1 mm), about 20 s a case on one core.
#   warpdfc run configs/slump-vs-yield.yaml
#   python experiments/slump_profile.py results/slump-vs-yield/cases/<id>.nc
name: slump-vs-yield
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.001
  E_Nm: 5.0e4
  E_Na: 1.0e8
  sigma_t: 200          # weak mortar bridges: the spread is set by tau0, not by cohesion
  tau0: 100
  eta_inf: 5            # low plastic viscosity: a longer stable step (viscous bound)
scene:
  kind: slump
  cone: mini
  lift_speed: 0.2       # 69 mm of lift (cone height + two diameters) in 0.345 s
  settle_time: 0.05
  spread_time: 0.3
solver:
  duration: 0.7         # >= settle_time + lift_height / lift_speed + spread_time = 0.695 s
  safety: 1.0
output:
  interval: 0.05
  fields: [x]
sweep:
  grid:
    material.tau0: [0, 25, 100, 400]
