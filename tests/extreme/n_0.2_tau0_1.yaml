# n = 0.2 with a small yield stress, tau0 = 1 Pa: the viscosity just above the regularisation rate far exceeds eta0.
# expect: runs
name: extreme-n_0.2_tau0_1
device: cpu
seed: 1
material: {n: 0.2, tau0: 1.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
