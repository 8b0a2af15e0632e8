# Highest yield stress of the range, tau0 = 1e4 Pa.
# expect: runs
name: extreme-tau0_1e4
device: cpu
seed: 1
material: {tau0: 10000.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
