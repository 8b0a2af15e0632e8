# Stiff and viscous mortar: tau0 = 1e4 Pa, n = 2, eta_inf = 1e4 Pa s (implicit).
# expect: runs
name: extreme-tau0_1e4_n_2_eta_1e4
device: cpu
seed: 1
material: {tau0: 10000.0, n: 2.0, eta_inf: 10000.0}
scene: {kind: bed, particles: 64}
solver: {duration: 0.02, viscous: implicit}
output:
  interval: 0.005
  fields: [x, v]
