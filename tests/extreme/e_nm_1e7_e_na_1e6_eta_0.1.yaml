# Mortar stiffer than the aggregate (E_Nm = 1e7, E_Na = 1e6 Pa) and barely viscous (eta_inf = 0.1 Pa s): the elastic bound of the soft contact rules (the step bound takes it). A lattice jittered by 1 %: with the default 5 % its start stores enough energy to throw particles past the neighbour list at this low viscosity (docs/stability.md).
# expect: runs
name: extreme-e_nm_1e7_e_na_1e6_eta_0.1
device: cpu
seed: 1
material: {E_Nm: 10000000.0, E_Na: 1000000.0, eta_inf: 0.1}
scene: {kind: bed, particles: 64, jitter: 0.01}
solver: {viscous: explicit, duration: 0.02}
output:
  interval: 0.005
  fields: [x, v]
