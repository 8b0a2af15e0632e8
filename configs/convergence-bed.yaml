# Convergence in the time step of a small packing: 125 particles settling in a padded box (the
# `bed` scene), three time treatments at steps 62.5 us / 2^k, k = 0..6. About 30 s on one CPU
# core.
#   warpdfc run configs/convergence-bed.yaml
#   python experiments/work_precision.py results/convergence-bed
#
# The bed starts on a jittered lattice at the zero-stress distance and sinks under its weight for
# 20 ms: many pair and wall contacts, each particle with its own transient, not at rest, so each
# case is measured against the finest step (largest centre distance over the 21 snapshots). The
# material is that of configs/convergence-settle.yaml (smooth law: Newtonian mortar, no tensile
# cap; E_Na = 1e6 Pa so that the stable bound, 8.5e-5 s with 12 contacts a particle, belongs to
# the contacts this packing has: its aggregates never touch). Here, unlike the single particle,
# the wall time grows with the number of steps.
name: convergence-bed
seed: 1
material:
  density: 2300
  aggregate_radius: 0.002
  mortar_thickness: 0.0015
  E_Nm: 5.0e4
  E_Na: 1.0e6
  sigma_t: null
  tau0: 0
  kappa0: 1
  eta_inf: 20
  n: 1.0
scene: {kind: bed, particles: 125, jitter: 0.05}
solver:
  duration: 0.02
output:
  interval: 0.001
  fields: [x, v]
sweep:
  grid:
    solver.dt: [6.25e-5, 3.125e-5, 1.5625e-5, 7.8125e-6, 3.90625e-6, 1.953125e-6, 9.765625e-7]
  cases:
    - {solver.integrator: symplectic_euler, solver.viscous: explicit}
    - {solver.integrator: symplectic_euler, solver.viscous: implicit}
    - {solver.integrator: velocity_verlet, solver.viscous: explicit}
