# No yield stress, tau0 = 0 (Newtonian mortar).
# expect: runs
name: extreme-tau0_0
device: cpu
seed: 1
material: {tau0: 0.0}
scene: {kind: bed, particles: 64}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
