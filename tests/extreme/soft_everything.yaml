# Everything soft: E_Na = 1e6 Pa, E_Nm = 1e3 Pa, tau0 = 0, eta_inf = 0.1 Pa s.
# expect: runs
name: extreme-soft_everything
device: cpu
seed: 1
material: {E_Na: 1000000.0, E_Nm: 1000.0, tau0: 0.0, eta_inf: 0.1}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
