# Thin (h/r = 0.05) and stiff (E_Nm = 1e7 Pa) mortar, lattice jitter 1 %.
# expect: runs
name: extreme-h_r_0.05_e_nm_1e7
device: cpu
seed: 1
material: {mortar_thickness: 0.0001, E_Nm: 10000000.0}
scene: {kind: bed, particles: 64, jitter: 0.01}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
